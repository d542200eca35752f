"""Every shipped case in cases/*.yaml validates and runs a few steps at coarse resolution.

A new case file is picked up by the glob; give it an entry in tests/coarse_cases.COARSE (the `--set`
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
from tests.coarse_cases import COARSE, MAX_PARTICLES

ROOT = Path(__file__).resolve().parents[1]
CASES = sorted((ROOT / "cases").glob("*.yaml"))
STEPS = 3

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def set_args(overrides):
    return [a for o in overrides for a in ("--set", o)]


def coarse(path: Path) -> list[str]:
    if path.stem not in COARSE:
        pytest.fail(f"{path.relative_to(ROOT)} has no entry in COARSE in tests/coarse_cases.py: add the --set "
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
    assert not missing, f"cases without an entry in COARSE (tests/coarse_cases.py): {missing}"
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
