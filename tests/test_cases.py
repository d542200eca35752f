"""Every shipped case in cases/*.yaml validates and runs a few steps at coarse resolution.

A new case file is picked up by the glob; give it an entry in COARSE (the `--set`
overrides that make it small) or test_every_case_has_coarse_overrides fails.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from csph.case.loader import load_case
from csph.cli import app
from csph.io.diagnostics import read_diagnostics
from csph.io.snapshots import read_snapshot

ROOT = Path(__file__).resolve().parents[1]
CASES = sorted((ROOT / "cases").glob("*.yaml"))
STEPS = 3
MAX_PARTICLES = 5000  # keeps every coarse run a second or two (the 3D moulds' walls need the most)

# By case file name: overrides that make the case coarse. A periodic axis must stay
# at least three neighbour-search radii long (about 3 * 2.2 * smoothing_ratio * spacing).
COARSE: dict[str, list[str]] = {
    # 3 x 3 x 6 fluid particles in the 3D box; the walls are most of the 2,000 particles
    "quickstart": [f"particles.spacing={0.2 / 3!r}"],
    # column 10 x 20 particles (4x coarser)
    "dam_break": ["particles.spacing=5.715e-3"],
    # the same, the gate widened to the 3 wall layers at this spacing
    "dam_break_gate": ["particles.spacing=5.715e-3", "walls.1.max=[0.074295, 0.1286]"],
    # 10 across, channel 12 spacings long, the plate 4 layers thick
    "couette_moving_wall": ["particles.spacing=1e-4", "domain.max=[1.2e-3, 1.4e-3]", "walls.1.max=[1.2e-3, 1.4e-3]",
                            "fluid_blocks.0.max=[1.2e-3, 1.0e-3]"],
    # 20 x 10 particles
    "hydrostatic": ["particles.spacing=0.05"],
    # 20 particles across; the periodic length 3e-4 m is only 6 spacings at 5e-5 m, too short for the
    # neighbour search, so the channel is made 6e-4 m long (the flow does not depend on that length)
    "poiseuille_newtonian": ["particles.spacing=5e-5", "domain.max=[6.0e-4, 1.0e-3]",
                             "fluid_blocks.0.max=[6.0e-4, 1.0e-3]"],
    # 20 x 20 particles in the periodic unit square
    "taylor_green": ["particles.spacing=0.05"],
    # 10 across, channel 12 spacings long
    "poiseuille_oldroyd_b": ["particles.spacing=1e-4", "domain.max=[1.2e-3, 1.0e-3]",
                             "fluid_blocks.0.max=[1.2e-3, 1.0e-3]"],
    # 10 across
    "poiseuille_xpp": ["particles.spacing=1e-4", "domain.max=[1.2e-3, 1.0e-3]", "fluid_blocks.0.max=[1.2e-3, 1.0e-3]"],
    # the drops: 20 across the disc, 10 across the sphere's radius
    "drop_2d": ["particles.spacing=0.1"],
    "drop_stretch": ["particles.spacing=0.1"],
    # 10 x 10 particles of the two-mode XPP melt
    "xpp_melt": ["particles.spacing=0.005"],
    # 10 fluid rings
    "spin_down": ["particles.spacing=0.1"],
    # 20 across the periodic cell
    "cylinder_array": ["particles.spacing=0.005"],
    # 16 across the channel
    "cylinder_channel_oldroyd_b": ["particles.spacing=0.005"],
    # the jets: a 1.2 x 1.2 x 2 cm box at d0 = 2 mm, the nozzle widened to 3 particles
    "jet_coiling": ["particles.spacing=0.002", "walls.0.max=[0.012, 0.012, 0.02]",
                    "inlets.0.centre=[0.006, 0.006, 0.02]", "inlets.0.diameter=0.006"],
    "jet_coiling_xpp": ["particles.spacing=0.002", "walls.0.max=[0.012, 0.012, 0.02]",
                        "inlets.0.centre=[0.006, 0.006, 0.02]", "inlets.0.diameter=0.006"],
    "two_inlet": ["particles.spacing=0.002", "walls.0.max=[0.024, 0.012, 0.02]", "inlets.0.centre=[0.006, 0.006, 0.02]",
                  "inlets.1.centre=[0.018, 0.006, 0.02]", "inlets.0.diameter=0.006", "inlets.1.diameter=0.006"],
    "two_inlet_newtonian": ["particles.spacing=0.002", "walls.0.max=[0.024, 0.012, 0.02]",
                            "inlets.0.centre=[0.006, 0.006, 0.02]", "inlets.1.centre=[0.018, 0.006, 0.02]",
                            "inlets.0.diameter=0.006", "inlets.1.diameter=0.006"],
    # the plane jets at D / 4 (1 mm), as in the stability sweep: a few hundred particles in 3 steps
    "two_inlet_2d": ["particles.spacing=1e-3"],
    "jet_2d": ["particles.spacing=1e-3"],
    # the rings shrunk to a 3.5 cm (1.6 cm) outer radius at a spacing the gate still holds 3 particles of
    "ring_die_casting": ["particles.spacing=3.75e-3", "walls.0.radius=0.035", "inlets.0.centre=[-0.035, 0, 0.01125]"],
    # the L-shaped STL mould at 3 mm, the nozzle widened to 3 particles
    "stl_mould": ["particles.spacing=0.003", "inlets.0.diameter=0.009"],
    "ring_fill": ["particles.spacing=1.6e-3", "walls.0.radius=0.016", "inlets.0.centre=[-0.016, 0, 0.005]",
                  "inlets.0.size=[0.005, 0.005]"],
}

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def set_args(overrides):
    return [a for o in overrides for a in ("--set", o)]


def coarse(path: Path) -> list[str]:
    if path.stem not in COARSE:
        pytest.fail(f"{path.relative_to(ROOT)} has no entry in COARSE in tests/test_cases.py: add the --set "
                    f"overrides (a coarser particles.spacing) that run it with at most {MAX_PARTICLES} particles",
                    pytrace=False)
    return COARSE[path.stem]


def test_cases_are_shipped():
    names = {p.stem for p in CASES}
    assert {"quickstart", "dam_break", "hydrostatic", "poiseuille_newtonian", "taylor_green"} <= names


def test_every_case_has_coarse_overrides():
    names = {p.stem for p in CASES}
    missing = sorted(names - set(COARSE))
    stale = sorted(set(COARSE) - names)
    assert not missing, f"cases without an entry in COARSE (tests/test_cases.py): {missing}"
    assert not stale, f"entries in COARSE without a case file in cases/: {stale}"


@pytest.mark.parametrize("path", CASES, ids=lambda p: p.stem)
def test_case_validates(path):
    result = invoke("validate", path)
    assert result.exit_code == 0, result.output
    assert f"{path}: valid" in result.stdout
    assert load_case(path).case.name == path.stem, "a shipped case's name should be its file name"


@pytest.mark.parametrize("path", CASES, ids=lambda p: p.stem)
def test_case_runs_coarse(path, tmp_path):
    overrides = coarse(path) + [f"time.max_steps={STEPS}"]
    out = tmp_path / path.stem
    result = invoke("run", path, *set_args(overrides), "--output", out)
    assert result.exit_code == 0, (result.output, result.exception)
    assert result.exception is None

    d = read_diagnostics(out / "diagnostics.csv")
    assert d["step"][0] == 0 and d["step"][-1] == STEPS
    assert 0 < d["time"][-1] < load_case(path).case.time.end
    for name, column in d.items():
        assert np.all(np.isfinite(column)), name
    if load_case(path).case.inlets:
        # inlets release fluid and add reserve layers: fluid never decreases, the reservoir is never empty
        assert np.all(np.diff(d["n_fluid"]) >= 0) and np.all(d["n_inlet_reserve"] > 0)
    else:
        assert np.all(d["n_fluid"] == d["n_fluid"][0]) and d["n_fluid"][0] > 0

    snapshots = sorted((out / "snapshots").glob("snapshot_*.h5"))
    assert len(snapshots) >= 2  # t = 0 and the last step
    first, last = read_snapshot(snapshots[0]), read_snapshot(snapshots[-1])
    n = len(first["id"])
    assert n <= MAX_PARTICLES, f"{path.stem}: {n} particles at the coarse spacing; make COARSE coarser"
    assert last["step"] == STEPS and np.array_equal(np.sort(last["id"]), np.arange(len(last["id"])))
    assert len(last["id"]) >= n
    assert np.all(np.isfinite(last["position"])) and np.all(np.isfinite(last["velocity"]))

    written = load_case(out / "case.yaml")
    assert written.case == load_case(path, tuple(overrides)).case
    assert "ERROR" not in (out / "run.log").read_text()


def _quickstart_comment() -> str:
    return "\n".join(line for line in (ROOT / "cases" / "quickstart.yaml").read_text().splitlines()
                     if line.startswith("#"))


def test_the_quickstart_comment_tells_its_particles_and_steps():
    import re

    from csph.case.derived import derive
    from csph.scene.build import build_scene

    comment = " ".join(_quickstart_comment().replace("#", " ").split())
    found = re.search(r"([\d,]+) particles \(([\d,]+) fluid, ([\d,]+) in the walls\); about ([\d,]+) steps", comment)
    assert found, comment
    total, fluid, walls, steps = (int(g.replace(",", "")) for g in found.groups())
    case = load_case(ROOT / "cases" / "quickstart.yaml").case
    counts = build_scene(case).counts
    assert (fluid, walls, total) == (counts["fluid"], counts["wall"], sum(counts.values()))
    assert steps == pytest.approx(derive(case).estimated_steps, rel=0.1)


@pytest.mark.slow
def test_the_quickstart_runs_without_a_warning(tmp_path):
    """README's first command, as a new user meets it: no warning, the density within guard.density_warning."""
    result = CliRunner().invoke(app, ["run", str(ROOT / "cases" / "quickstart.yaml"), "-o", str(tmp_path / "qs"),
                                      "--no-progress"])
    assert result.exit_code == 0, result.output
    assert "warning" not in result.stderr, result.stderr
    d = read_diagnostics(tmp_path / "qs" / "diagnostics.csv")
    assert d["time"][-1] == pytest.approx(0.5) and float(np.max(d["max_density_error"])) < 0.03
