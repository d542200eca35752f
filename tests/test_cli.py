"""The command line: exit codes, messages without tracebacks, nothing written on bad input."""

from __future__ import annotations

import json
import sys
import types
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from csph import __version__
from csph.cli import app
from csph.errors import OutputError, SimulationError

from tests.helpers import LINE, VALID, VALID_TEXT, dump, edit, with_

runner = CliRunner()


@pytest.fixture
def case_file(tmp_path):
    def write(text: str = VALID_TEXT, name: str = "case.yaml") -> Path:
        p = tmp_path / name
        p.write_text(text)
        return p

    return write


@pytest.fixture
def fake_run(monkeypatch):
    """Stand in for csph.engine.run so these tests never start the engine."""
    calls = []
    module = types.ModuleType("csph.engine.run")

    def run_case(loaded, output_dir=None, overwrite=False, progress=True, warnings=None, max_wall_time=None, comm=None,
                 measures=None):
        calls.append({"loaded": loaded, "output_dir": output_dir, "overwrite": overwrite, "progress": progress,
                      "warnings": warnings, "max_wall_time": max_wall_time, "comm": comm})
        if module.raise_ is not None:
            raise module.raise_
        out = Path(output_dir) if output_dir is not None else Path("runs") / loaded.case.name
        out.mkdir(parents=True)
        (out / "case.yaml").write_text(loaded.resolved_yaml())
        return out

    module.run_case = run_case
    module.raise_ = None
    monkeypatch.setitem(sys.modules, "csph.engine.run", module)
    return module, calls


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def assert_user_error(result, *fragments, code=2):
    assert result.exit_code == code, (result.exit_code, result.output)
    assert "Traceback" not in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    for f in fragments:
        assert f in result.stderr, (f, result.stderr)


def test_version():
    result = invoke("--version")
    assert result.exit_code == 0 and result.stdout.strip() == f"csph {__version__}"


def test_help_lists_commands():
    result = invoke("--help")
    assert result.exit_code == 0
    for command in ("validate", "schema", "run", "bench", "measure"):
        assert command in result.stdout


def test_validate_prints_summary(case_file):
    p = case_file()
    result = invoke("validate", p)
    assert result.exit_code == 0, result.output
    out = result.stdout
    for fragment in ("tank", "2D", "fluid 200", "wall", "inlet reserve 0", "0.05 m", "0.065 m", "acoustic",
                     "(binding)", "adaptive", "Re = ", "Ma = ", "steps", "memory", "valid"):
        assert fragment in out, (fragment, out)
    assert "warning" not in out


def test_validate_summarises_a_viscoelastic_case():
    case = Path(__file__).resolve().parent.parent / "cases" / "poiseuille_oldroyd_b.yaml"
    result = invoke("validate", case, "--set", "scheme.gradient=csph")
    assert result.exit_code == 0, result.output
    out = " ".join(result.stdout.split())
    assert "oldroyd_b, rho0 = 1000 kg/m^3, nu0 = 1e-06 m^2/s, beta0 = 0.3; 1 mode(s): G0 0.007 Pa, lambda0b 0.1 s" in out
    assert "gradient csph" in out and "relaxation 0.025 s" in out
    # Wi = lambda U / L = 0.1 s * 2.5e-5 m/s / 1e-3 m
    assert "Wi = lambda0b U / L = 0.0025" in out
    # 765 B + 3 arrays of 4 components + A^-1 (2 x 2) and a flag
    assert f"({765 + 96 + 33} B per particle)" in out


@pytest.mark.parametrize("case, ratio", [("poiseuille_newtonian", "1.5"), ("dam_break", "0.5")])
def test_validate_gives_the_extrapolated_midpoints_limits_and_cost(case, ratio):
    """A third of the viscous limit, and the evaluations against the predictor-corrector's: more where
    viscosity sets the step (the channel), half where the acoustic limit does (the dam break)."""
    path = Path(__file__).resolve().parent.parent / "cases" / f"{case}.yaml"
    plain = " ".join(invoke("validate", path).stdout.split())
    result = invoke("validate", path, "--set", "time.integrator=extrapolated_midpoint")
    assert result.exit_code == 0, result.output
    out = " ".join(result.stdout.split())
    assert f"needs {ratio} times the predictor-corrector's evaluations" in out
    # the rates before the last, 3 in 2D (measured by csph bench in 3D: 699 against 667 B, 4 rates)
    assert f"({765 + 3 * 8} B per particle)" in out
    viscous = [float(text.split("viscous ")[1].split(" s")[0]) for text in (plain, out)]
    assert viscous[1] == pytest.approx(viscous[0] / 3, rel=1e-3)


@pytest.mark.parametrize("case, sets, shifting", [
    ("cylinder_channel_oldroyd_b", [], "shifting fickian (every fluid particle, voids included)"),
    ("cylinder_channel_oldroyd_b", ["scheme.particle_shifting.free_surface=divergence"],
     "shifting fickian (free-surface particles left alone)"),
    ("jet_2d", [], "shifting fickian (free-surface particles left alone)"),
])
def test_validate_says_which_particles_shifting_moves(case, sets, shifting):
    path = Path(__file__).resolve().parent.parent / "cases" / f"{case}.yaml"
    args = [a for s in sets for a in ("--set", s)]
    result = invoke("validate", path, *args)
    assert result.exit_code == 0, result.output
    assert shifting in " ".join(result.stdout.split())


def test_validate_names_the_moving_walls():
    case = Path(__file__).resolve().parent.parent / "cases" / "dam_break_gate.yaml"
    result = invoke("validate", case, "--set", "walls.1.motion={velocity: [0.0, 1.2], start: 0.01, end: 0.1}")
    assert result.exit_code == 0, result.output
    assert "walls.1: 1.2 m/s from 0.01 s to 0.1 s" in " ".join(result.stdout.split())


def test_validate_with_set_and_warnings(case_file):
    result = invoke("validate", case_file(), "--set", "equation_of_state.sound_speed=10", "--set", "time.step=1e-4")
    assert result.exit_code == 0, result.output
    assert "fixed 0.0001 s" in result.stdout
    assert "warning: --set equation_of_state.sound_speed: Mach number" in result.stdout
    assert "--set equation_of_state.sound_speed=10" in result.stdout and "--set time.step=1e-4" in result.stdout


def test_validate_warns_about_3d_csph_on_a_free_surface_without_shifting():
    case = Path(__file__).resolve().parent.parent / "cases" / "drop_stretch.yaml"
    result = invoke("validate", case, "--set", "scheme.gradient=csph")
    assert result.exit_code == 0, result.output
    assert "csph in 3D with a free surface and no particle shifting" in result.stdout
    quiet = invoke("validate", case, "--set", "scheme.gradient=csph", "--set", "scheme.particle_shifting.form=fickian")
    assert quiet.exit_code == 0 and "warning" not in quiet.stdout


BAD_INPUTS = {
    "malformed YAML": (
        lambda: edit(VALID_TEXT, "  density: 1000.0", "  density: [1000.0"),
        [":", "malformed YAML"],
    ),
    "unknown key": (
        lambda: edit(VALID_TEXT, "  spacing: 0.05", "  spacing: 0.05\n  spasing: 0.1"),
        [f"case.yaml:{LINE['spacing'] + 1}:3: particles.spasing: unknown key", "expected one of: spacing", "(got 0.1)"],
    ),
    "wrong type": (
        lambda: edit(VALID_TEXT, "  end: 0.5", "  end: soon"),
        [f"case.yaml:{LINE['end']}:8: time.end: must be a valid number", "(got 'soon')"],
    ),
    "missing field": (
        lambda: edit(VALID_TEXT, "  density: 1000.0\n", ""),
        [f"case.yaml:{LINE['fluid']}:1: fluid.density: missing required field", "kg/m^3"],
    ),
    "non-positive spacing": (
        lambda: edit(VALID_TEXT, "spacing: 0.05", "spacing: 0"),
        [f"case.yaml:{LINE['spacing']}:12: particles.spacing: must be greater than or equal to 1e-08; its range is "
         f"1e-08 <= spacing <= 1000 m (got 0)"],
    ),
    "non-positive density": (
        lambda: edit(VALID_TEXT, "density: 1000.0", "density: -1000.0"),
        [f"case.yaml:{LINE['density']}:12: fluid.density: must be greater than or equal to 0.001; its range is "
         f"0.001 <= density <= 100000 kg/m^3 (got -1000.0)"],
    ),
    "non-positive viscosity": (
        lambda: edit(VALID_TEXT, "kinematic_viscosity: 1.0e-6", "kinematic_viscosity: -1e-6"),
        [f"case.yaml:{LINE['viscosity']}:24: fluid.kinematic_viscosity: must be greater than or equal to 1e-09; its "
         f"range is 1e-09 <= kinematic_viscosity <= 1e+09 m^2/s (got -1e-06)"],
    ),
    "non-positive sound speed": (
        lambda: edit(VALID_TEXT, "sound_speed: 40.0", "sound_speed: 0.0"),
        [f"case.yaml:{LINE['sound_speed']}:16: equation_of_state.sound_speed: must be greater than 0; its range is "
         f"0 < sound_speed <= 100000 m/s (got 0.0)"],
    ),
    "absurd density": (
        lambda: edit(VALID_TEXT, "density: 1000.0", "density: 1e308"),
        [f"case.yaml:{LINE['density']}:12: fluid.density: must be less than or equal to 100000; its range is "
         f"0.001 <= density <= 100000 kg/m^3 (got 1e+308)"],
    ),
    "a boolean for a number": (
        lambda: edit(VALID_TEXT, "spacing: 0.05", "spacing: true"),
        [f"case.yaml:{LINE['spacing']}:12: particles.spacing: must be a number, not a boolean", "(got true)"],
    ),
    "fluid outside its container": (
        lambda: edit(VALID_TEXT, "  - min: [0.0, 0.0]\n    max: [1.0, 0.5]", "  - min: [2.0, 0.0]\n    max: [3.0, 0.5]"),
        [f"case.yaml:{LINE['block0']}:5: fluid_blocks.0: fluid outside its container", "[[2.0, 0.0], [3.0, 0.5]]"],
    ),
    "fluid overlapping wall": (
        lambda: edit(VALID_TEXT, "    max: [1.0, 0.5]", "    max: [1.2, 0.5]"),
        [f"case.yaml:{LINE['block0.max']}:5: fluid_blocks.0.max: fluid overlapping wall walls.0", "(got [1.2, 0.5])"],
    ),
    "fixed step above the limits": (
        lambda: edit(VALID_TEXT, "  end: 0.5", "  end: 0.5\n  step: 0.01"),
        [f"case.yaml:{LINE['end'] + 1}:9: time.step: fixed time step 0.01 s is above the stability limit",
         "remove time.step", "(got 0.01)"],
    ),
}


@pytest.mark.parametrize("command", ["validate", "run"])
@pytest.mark.parametrize("kind", list(BAD_INPUTS))
def test_bad_input_exit_2_no_traceback_no_output(kind, command, case_file, tmp_path, monkeypatch, fake_run):
    make_text, fragments = BAD_INPUTS[kind]
    case_file(make_text())
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    runs = [[command, "case.yaml"]]
    if command == "run":
        runs.append([command, "case.yaml", "--output", out, "--overwrite"])
    for args in runs:
        result = invoke(*args)
        assert_user_error(result, *fragments)
    assert not out.exists() and not (tmp_path / "runs").exists()
    assert fake_run[1] == []  # the engine was never called


@pytest.mark.parametrize("command", ["validate", "run"])
def test_missing_case_file(command, tmp_path, monkeypatch, fake_run):
    monkeypatch.chdir(tmp_path)
    result = invoke(command, "nope.yaml")
    assert_user_error(result, "nope.yaml: case file not found")
    assert not (tmp_path / "runs").exists()


def test_bad_set_exit_2(case_file, tmp_path, monkeypatch, fake_run):
    monkeypatch.chdir(tmp_path)
    result = invoke("run", case_file(), "--set", "time.end=-1", "--set", "time.nope=1")
    assert_user_error(result, "--set time.end: must be greater than 0; its range is 0 < end <= 1e+06 s (got -1)",
                      "--set time.nope: no key 'nope'")
    assert not (tmp_path / "runs").exists()


def test_run_calls_engine(case_file, tmp_path, monkeypatch, fake_run):
    module, calls = fake_run
    monkeypatch.chdir(tmp_path)
    p = case_file()
    result = invoke("run", p, "--set", "time.end=0.25", "--output", tmp_path / "o", "--overwrite", "--no-progress")
    assert result.exit_code == 0, result.output
    (call,) = calls
    assert call["output_dir"] == tmp_path / "o" and call["overwrite"] is True and call["progress"] is False
    assert call["loaded"].case.time.end == 0.25
    written = yaml.safe_load((tmp_path / "o" / "case.yaml").read_text())
    assert written["time"]["end"] == 0.25
    # defaults: output folder chosen by the engine, progress on, no overwrite
    result = invoke("run", p)
    assert result.exit_code == 0, result.output
    assert calls[1]["output_dir"] is None and calls[1]["overwrite"] is False and calls[1]["progress"] is True


def test_run_prints_warnings(case_file, tmp_path, monkeypatch, fake_run):
    monkeypatch.chdir(tmp_path)
    result = invoke("run", case_file(), "--set", "equation_of_state.sound_speed=10")
    assert result.exit_code == 0, result.output
    assert "warning: --set equation_of_state.sound_speed: Mach number" in result.stderr
    assert "density errors of about Ma^2 = " in result.stderr
    # and hands them to the run, which writes them into run.log
    (warning,) = fake_run[1][0]["warnings"]
    assert "Mach number" in warning


@pytest.mark.parametrize("error, code", [(OutputError("runs/tank is not empty; use --overwrite"), 2),
                                         (SimulationError("non-finite density at step 12"), 3)])
def test_run_engine_errors(error, code, case_file, tmp_path, monkeypatch, fake_run):
    module, _ = fake_run
    module.raise_ = error
    monkeypatch.chdir(tmp_path)
    result = invoke("run", case_file())
    assert_user_error(result, error.message, code=code)


def test_schema_is_json_and_validates(case_file):
    jsonschema = pytest.importorskip("jsonschema")
    result = invoke("schema")
    assert result.exit_code == 0
    schema = json.loads(result.stdout)
    jsonschema.Draft7Validator.check_schema(schema)
    jsonschema.Draft7Validator(schema).validate(VALID)
    assert list(jsonschema.Draft7Validator(schema).iter_errors(with_("fluid.density", 0)))
    root = Path(__file__).resolve().parents[1]
    from csph.case.loader import load_case

    for path in sorted((root / "cases").glob("*.yaml")):
        jsonschema.Draft7Validator(schema).validate(load_case(path).data)


def test_bench_passes_options(monkeypatch):
    calls = []
    module = types.ModuleType("csph.bench")
    module.main = lambda **kw: calls.append(kw)
    monkeypatch.setitem(sys.modules, "csph.bench", module)
    result = invoke("bench", "--particles", "1000", "--threads", "1,2", "--steps", "5")
    assert result.exit_code == 0, result.output
    pc = {"integrator": "predictor_corrector"}
    assert calls == [{"particles": 1000, "threads": [1, 2], "steps": 5, "model": "newtonian", "gradient": "tsph",
                      "precision": "float64", "viscous_form": "morris", **pc}]
    result = invoke("bench")
    assert result.exit_code == 0 and calls[-1] == {"model": "newtonian", "gradient": "tsph", "precision": "float64",
                                                   "viscous_form": "morris", **pc}
    result = invoke("bench", "--model", "xpp", "--gradient", "csph", "--precision", "float32", "--viscosity", "split",
                    "--integrator", "extrapolated_midpoint")
    assert result.exit_code == 0 and calls[-1] == {"model": "xpp", "gradient": "csph", "precision": "float32",
                                                   "viscous_form": "split", "integrator": "extrapolated_midpoint"}
    assert_user_error(invoke("bench", "--integrator", "euler"),
                      "--integrator: expected predictor_corrector or extrapolated_midpoint")
    assert_user_error(invoke("bench", "--precision", "half"), "--precision: expected float64 or float32")
    assert_user_error(invoke("bench", "--viscosity", "cross"), "--viscosity: expected morris, stress or split")
    result = invoke("bench", "--threads", "one")
    assert_user_error(result, "--threads: expected a comma-separated list")
    assert_user_error(invoke("bench", "--model", "giesekus"), "--model: expected newtonian or xpp")


def test_unexpected_error_is_not_swallowed(case_file, fake_run, tmp_path, monkeypatch):
    """A fault in csph is reported (exit code 4, its type and message), not passed off as success or as the
    user's error; the traceback comes only with --debug."""
    module, _ = fake_run
    module.raise_ = RuntimeError("a bug")
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("CSPH_DEBUG", raising=False)
    result = invoke("run", case_file())
    assert result.exit_code == 4 and "internal error: RuntimeError: a bug" in result.stderr
    assert "Traceback" not in result.output
    result = invoke("--debug", "run", case_file())
    assert result.exit_code == 4 and "Traceback" in result.stderr


def test_validate_all_problems_at_once(case_file):
    text = edit(VALID_TEXT, "spacing: 0.05", "spacing: -1")
    text = edit(text, "density: 1000.0", "density: 0")
    result = invoke("validate", case_file(text))
    assert_user_error(result, "particles.spacing", "fluid.density")
    assert len(result.stderr.strip().splitlines()) == 2


def test_validate_data_dump_round_trip(case_file):
    """VALID dumped to YAML validates; the validated case, dumped (resolved_yaml) and loaded back, is the same
    Case with VALID's values; and the dumped text validates again with the same report."""
    from csph.case.loader import load_case, load_case_text
    from csph.case.schema import Case

    p = case_file(dump(VALID))
    first = invoke("validate", p)
    assert first.exit_code == 0, first.output
    validated = load_case(p, []).case
    assert validated == Case.model_validate(VALID)
    text = load_case(p, []).resolved_yaml()
    back = load_case_text(text, "resolved.yaml", []).case
    assert back == validated
    assert back.model_dump(mode="json") == validated.model_dump(mode="json")
    assert back.name == "tank" and back.particles.spacing == 0.05 and list(back.body_force) == [0.0, -9.81]
    q = case_file(text, "resolved.yaml")
    again = invoke("validate", q)
    assert again.exit_code == 0, again.output
    # the same report, but for the file's name
    assert again.stdout.replace(str(q), "FILE") == first.stdout.replace(str(p), "FILE")


def test_bench_measures_a_small_box():
    """The bench's own measurement on a small box: counts, neighbours and memory are what they should be."""
    import csph.bench as bench

    r = bench._measure(2000, 2, "xpp", "csph")
    assert r["fluid"] == pytest.approx(2000, rel=0.3) and r["particles"] > r["fluid"]
    # h = 1.3 d0 in 3D: a full search sphere (radius 2.2 h = 2.86 d0) holds about 98 lattice neighbours
    assert 40 < r["neighbours_per_fluid_particle"] < 98
    assert r["bytes_per_particle"] < 1024
    assert r["particle_steps_per_second"] > 0 and r["rebuild_seconds"] > 0 and r["evaluation_seconds"] > 0


def test_rheometry_writes_sweeps_and_plots(tmp_path):
    case = Path(__file__).resolve().parent.parent / "cases" / "xpp_melt.yaml"
    out = tmp_path / "rh"
    result = invoke("rheometry", case, "--output", out, "--rates", "1:100:3")
    assert result.exit_code == 0, result.output
    names = sorted(p.name for p in out.iterdir())
    assert names == ["case.yaml", "csph-folder.json", "startup.png", "startup_planar.csv", "startup_shear.csv",
                     "startup_uniaxial.csv", "steady.png", "steady_planar.csv", "steady_shear.csv",
                     "steady_uniaxial.csv"]
    rows = (out / "steady_shear.csv").read_text().splitlines()
    assert rows[0] == "rate,eta,psi1,psi2" and len(rows) == 4
    # near the zero-shear limit eta0 = rho0 nu0 = 11 Pa s at the lowest rate (1/s, Wi = 0.1 for the slow mode)
    assert float(rows[1].split(",")[1]) == pytest.approx(11.0, rel=5e-3)  # 10.977: slight thinning at Wi 0.1
    # a second run refuses the folder, and --rates is checked
    assert invoke("rheometry", case, "--output", out).exit_code == 2
    bad = invoke("rheometry", case, "--output", tmp_path / "x", "--rates", "10:1:3")
    assert bad.exit_code == 2 and "--rates: expected MIN:MAX:COUNT" in bad.stderr


def test_rheometry_refuses_a_newtonian_case(case_file, tmp_path):
    result = invoke("rheometry", case_file(), "--output", tmp_path / "rh")
    assert result.exit_code == 2 and "fluid.model is newtonian" in result.stderr
    assert not (tmp_path / "rh").exists()


def test_table1_case_is_the_paper_drop():
    import csph.bench as bench
    from csph.scene.build import build_scene

    case = bench.table1_case("csph")
    scene = build_scene(case)
    # the paper ran 113,081 particles; the lattice sphere of radius 0.5 m at d0 = 0.0167 m holds 112,543
    assert abs(scene.counts["fluid"] - 113_081) / 113_081 < 0.01
    assert case.time.step == 1e-5 and case.scheme.gradient == "csph"


def test_preview_writes_pictures_and_a_vtu_paraview_reads(tmp_path):
    import meshio
    import numpy as np

    root = Path(__file__).resolve().parents[1]
    out = tmp_path / "preview"
    result = invoke("preview", root / "cases" / "ring_fill.yaml", "--set", "particles.spacing=1.6e-3", "-o", out)
    assert result.exit_code == 0, result.output
    assert (out / "preview_3d.png").stat().st_size > 0 and (out / "preview_slice.png").stat().st_size > 0
    mesh = meshio.read(out / "preview.vtu")
    kind = mesh.point_data["kind"]
    assert np.count_nonzero(kind == 1) == 7780 and np.count_nonzero(kind == 2) == 48  # walls and the gate's reservoir


def test_plot_writes_the_diagnostics_and_snapshot_pictures(tmp_path):
    root = Path(__file__).resolve().parents[1]
    run_dir = tmp_path / "run"
    result = invoke("run", root / "cases" / "drop_2d.yaml", "--set", "particles.spacing=0.1", "--set",
                    "time.max_steps=3", "--output", run_dir, "--no-progress")
    assert result.exit_code == 0, result.output
    result = invoke("plot", run_dir, "--field", "pressure")
    assert result.exit_code == 0, result.output
    pictures = sorted(p.name for p in (run_dir / "plots").glob("*.png"))
    snapshots = sorted((run_dir / "snapshots").glob("*.h5"))
    assert "diagnostics.png" in pictures and len(pictures) == 1 + len(snapshots)
    bad = invoke("plot", run_dir, "--field", "vorticity")
    assert bad.exit_code == 2 and "--field" in bad.output
    assert invoke("plot", tmp_path).exit_code == 2  # not a run folder



def _two_mode_run(folder: Path, snapshot: bool = True) -> Path:
    """A run folder of cases/xpp_melt.yaml (2D, two polymer modes) with one snapshot of 12 particles,
    written by hand: what csph plot reads, without running the engine."""
    import h5py
    import numpy as np

    root = Path(__file__).resolve().parents[1]
    folder.mkdir()
    (folder / "case.yaml").write_text((root / "cases" / "xpp_melt.yaml").read_text())
    (folder / "diagnostics.csv").write_text("step,time [s],kinetic_energy [J]\n0,0.0,0.0\n10,0.01,1e-4\n")
    if snapshot:
        (folder / "snapshots").mkdir()
        n = 12
        rng = np.random.default_rng(1)
        with h5py.File(folder / "snapshots" / "snapshot_000000.h5", "w") as f:
            f.attrs.update(time=0.01, step=10, dt=1e-3)
            g = f.create_group("particles")
            g["id"] = np.arange(n)
            g["kind"] = np.zeros(n, dtype=np.int8)
            g["position"] = rng.random((n, 2)) * 0.05
            g["velocity"] = rng.random((n, 2))
            g["pressure"] = rng.random(n)
            g["density"] = 1100.0 + rng.random(n)
            g["mass"] = np.full(n, 0.0275)
            g["polymer_stress"] = rng.random((n, 2, 4))
    return folder


@pytest.mark.parametrize("field,fragments", [
    ("tau_xx_2", ["'tau_xx_2' asks for polymer mode 2", "2 modes, numbered from 0 (0 to 1)", "--field tau_xx_1"]),
    ("tau_qq", ["'tau_qq' is not a polymer stress component of this 2D run", "tau_<xx|yy|xy|zz>[_<mode>]"]),
    ("tau_xy_a", ["polymer mode 'a', which is not a mode number", "--field tau_xy_1"]),
    ("tau_xy_-1", ["polymer mode '-1', which is not a mode number"]),
    ("tau_xy_1_0", ["'tau_xy_1_0' is not a polymer stress component"]),
    ("w", ["'w' is the z velocity and this run is 2D", "--field v"]),
    ("vorticity", ["'vorticity' is not a field", "--field speed"]),
])
def test_plot_refuses_a_field_the_run_does_not_have(tmp_path, field, fragments):
    # a clear one-paragraph refusal naming the option, the value, the fields and modes there are and the fix;
    # exit code 2 and nothing written
    run_dir = _two_mode_run(tmp_path / "run")
    result = invoke("plot", run_dir, "--field", field)
    assert_user_error(result, "--field: ", *fragments,
                      "this run's fields are u, v, speed, pressure, density and the polymer stress "
                      "tau_<xx|yy|xy|zz>[_<mode>] for modes 0 to 1")
    assert "\n" not in result.stderr.strip()
    assert not (run_dir / "plots").exists()
    # the same from the case when the run has no snapshot
    if field == "tau_xx_2":
        bare = _two_mode_run(tmp_path / "bare", snapshot=False)
        assert_user_error(invoke("plot", bare, "--field", field), "asks for polymer mode 2", "0 to 1")
        assert invoke("plot", bare, "--field", "tau_xx_1").exit_code == 0


def test_plot_colours_by_any_mode_s_stress_and_refuses_it_on_a_newtonian_run(tmp_path):
    import h5py
    import numpy as np

    from csph.io.pictures import field_values
    from csph.io.snapshots import read_snapshot

    run_dir = _two_mode_run(tmp_path / "run")
    result = invoke("plot", run_dir, "--field", "tau_xy_1")
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in (run_dir / "plots").iterdir()) == ["diagnostics.png", "snapshot_000000.png"]
    snap = read_snapshot(run_dir / "snapshots" / "snapshot_000000.h5")
    assert np.array_equal(field_values(snap, "tau_xy_1"), snap["polymer_stress"][:, 1, 2])  # 2D: xx, yy, xy, zz
    assert np.array_equal(field_values(snap, "tau_zz"), snap["polymer_stress"][:, 0, 3])
    with h5py.File(run_dir / "snapshots" / "snapshot_000000.h5", "a") as f:
        del f["particles/polymer_stress"]
    assert_user_error(invoke("plot", run_dir, "--field", "tau_xy"),
                      "--field: 'tau_xy' is a polymer stress and this run's fluid is Newtonian",
                      "this run's fields are u, v, speed, pressure, density;", "--field speed")


def test_measure_prints_the_fill_measures_of_each_snapshot(tmp_path):
    # a 2D jet from a slot into an open box: the measures at each snapshot are diagnostics.csv's row there
    import numpy as np

    from csph.io.diagnostics import read_diagnostics

    case = {
        "name": "slot", "dimension": 2, "particles": {"spacing": 1e-3},
        "fluid": {"density": 1000.0, "kinematic_viscosity": 1e-3},
        "equation_of_state": {"form": "linear", "sound_speed": 20.0},
        "scheme": {"viscous_form": "split"}, "time": {"end": 0.004}, "body_force": [0.0, -9.81],
        "walls": [{"type": "box", "min": [0.0, 0.0], "max": [0.04, 0.05], "open": ["+y"]}],
        "inlets": [{"shape": "circle", "centre": [0.02, 0.05], "direction": [0, -1], "diameter": 0.006,
                    "velocity": 0.5}],
        "output": {"every": 0.002},
    }
    case_path = tmp_path / "slot.yaml"
    case_path.write_text(yaml.safe_dump(case))
    run_dir = tmp_path / "run"
    assert invoke("run", case_path, "--output", run_dir, "--no-progress").exit_code == 0
    result = invoke("measure", run_dir)
    assert result.exit_code == 0, result.output
    lines = result.stdout.strip().splitlines()
    names = lines[0].split()
    assert names == ["time", "n_fluid", "lost_particles", "fill_fraction", "inlet0_jet_length",
                     "inlet0_excursion", "inlet0_bend", "inlet0_front"]
    rows = [dict(zip(names, map(float, line.split()))) for line in lines[1:]]
    assert len(rows) == len(list((run_dir / "snapshots").glob("snapshot_*.h5"))) == 3
    diag = read_diagnostics(run_dir / "diagnostics.csv")
    for row in rows:
        k = int(np.argmin(np.abs(diag["time"] - row["time"])))
        for name in names:
            assert row[name] == pytest.approx(diag[name][k], rel=1e-3, abs=1e-12), (name, row, k)
    assert rows[-1]["fill_fraction"] > 0 and rows[-1]["inlet0_jet_length"] > rows[1]["inlet0_jet_length"] > 0
    assert "measures" in invoke("measure", "--help").stdout
    not_a_run = invoke("measure", tmp_path)
    assert not_a_run.exit_code == 2 and "not a csph run folder" in not_a_run.output


# ---------------------------------------------------------------------------------------------
# folders csph did not write are never overwritten


def _fingerprint(folder: Path) -> dict:
    return {str(p.relative_to(folder)): (p.read_bytes(), p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _refused(result) -> str:
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    message = result.stderr.strip()
    assert message and "\n" not in message
    return message


XPP_MELT = Path(__file__).resolve().parents[1] / "cases" / "xpp_melt.yaml"


def test_rheometry_overwrite_replaces_only_a_folder_csph_wrote(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "steady_shear.csv").write_text("my own measurements")
    (out / "notes.txt").write_text("mine")
    before = _fingerprint(out)
    message = _refused(invoke("rheometry", XPP_MELT, "--output", out, "--overwrite", "--rates", "1:100:2"))
    assert "not a folder csph wrote" in message and "nothing was deleted" in message
    assert _fingerprint(out) == before

    # the case file being run is never deleted, even from a folder csph rheometry wrote
    own = tmp_path / "rh"
    own.mkdir()
    from csph.io.output import write_marker

    write_marker(own, "rheometry")
    case = own / "case.yaml"
    case.write_text(XPP_MELT.read_text())
    before = _fingerprint(own)
    assert "the case file" in _refused(invoke("rheometry", case, "--output", own, "--overwrite", "--rates", "1:100:2"))
    assert _fingerprint(own) == before


def test_preview_writes_only_into_a_folder_of_its_own(tmp_path, case_file):
    case = case_file()
    out = tmp_path / "pictures"
    out.mkdir()
    (out / "preview_slice.png").write_bytes(b"my own picture")
    before = _fingerprint(out)
    message = _refused(invoke("preview", case, "-o", out))
    assert "csph preview writes only into an empty folder or one it wrote" in message
    assert _fingerprint(out) == before
    # its own folder it rewrites, as often as asked
    own = tmp_path / "own"
    assert invoke("preview", case, "-o", own).exit_code == 0
    assert invoke("preview", case, "-o", own).exit_code == 0
    assert (own / "preview.vtu").is_file() and (own / "csph-folder.json").is_file()


# ---------------------------------------------------------------------------------------------
# csph validate: the expected run time, with its basis


def _validate_text(result) -> str:
    assert result.exit_code == 0, result.output
    return " ".join(result.stdout.split())  # the table wraps its cells


def test_validate_estimates_the_run_time_from_a_conservative_figure_without_a_bench(case_file, tmp_path,
                                                                                   monkeypatch):
    import re

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "no-cache"))
    text = _validate_text(invoke("validate", case_file()))
    steps = int(re.search(r"steps about ([\d,]+) to", text).group(1).replace(",", ""))
    total = int(re.search(r"total ([\d,]+)", text).group(1).replace(",", ""))
    found = re.search(r"run time about (\d+) s of stepping \(([\d,]+) steps x ([\d,]+) particles at 5e5 "
                      r"particle-steps/s\), plus set-up and compilation: 15 to 45 s on a first run", text)
    assert found, text
    assert int(found.group(2).replace(",", "")) == steps and int(found.group(3).replace(",", "")) == total
    assert int(found.group(1)) == round(steps * total / 5e5)
    assert "no csph bench recorded on this machine: a conservative 5e5 particle-steps/s" in text


def test_validate_estimates_the_run_time_from_the_last_bench_on_this_machine(case_file, tmp_path, monkeypatch):
    import re

    from csph.estimate import record_bench, scheme_of

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setenv("NUMBA_NUM_THREADS", "2")
    monkeypatch.setattr("numba.config.NUMBA_NUM_THREADS", 2)
    newtonian_tsph = scheme_of("newtonian", "tsph", "predictor_corrector")
    record_bench([{"threads": 1, "particles": 150616, "particle_steps_per_second": 1.0e6},
                  {"threads": 2, "particles": 150616, "particle_steps_per_second": 2.0e6}], newtonian_tsph)
    text = _validate_text(invoke("validate", case_file()))
    found = re.search(r"\(([\d,]+) steps x ([\d,]+) particles at 2e6 particle-steps/s\)", text)
    assert found, text
    assert "csph bench on this machine" in text and "2 thread(s)" in text
    # a corrected gradient, which the bench did not time, is scaled by the measured ratio (63 %)
    text = _validate_text(invoke("validate", case_file(), "--set", "scheme.gradient=csph"))
    assert "at 1.2e6 particle-steps/s" in text and "times 0.62 for this case's Newtonian CSPH" in text


def test_bench_records_of_another_machine_or_another_scheme_are_told_apart(tmp_path, monkeypatch):
    import json

    from csph.case.loader import load_case_text
    from csph.estimate import estimate_run_time, record_bench, scheme_of

    path = tmp_path / "bench.json"
    case = load_case_text(VALID_TEXT).case
    record_bench([{"threads": 1, "particles": 1000, "particle_steps_per_second": 4.0e6}],
                 scheme_of("newtonian", "tsph", "extrapolated_midpoint"), path)
    estimate = estimate_run_time(case, 100, 1000, threads=1, path=path)
    # the bench's one-evaluation step is half the cost of this case's predictor-corrector
    assert estimate.measured and estimate.rate == pytest.approx(2.0e6) and estimate.seconds == pytest.approx(0.05)
    data = json.loads(path.read_text())
    data["entries"][0]["host"] = "another-machine"
    path.write_text(json.dumps(data))
    estimate = estimate_run_time(case, 100, 1000, threads=1, path=path)
    assert not estimate.measured and estimate.rate == 5.0e5


def test_the_run_time_estimate_counts_the_implicit_viscous_solve(tmp_path):
    from csph.case.loader import load_case_text
    from csph.estimate import RELATIVE_COST, estimate_run_time, record_bench, scheme_of

    path = tmp_path / "bench.json"
    explicit = load_case_text(VALID_TEXT).case
    implicit = load_case_text(VALID_TEXT, overrides=["time.viscosity=implicit"]).case
    record_bench([{"threads": 1, "particles": 1000, "particle_steps_per_second": 4.0e6}],
                 scheme_of("newtonian", "tsph", "predictor_corrector"), path)
    slower = estimate_run_time(implicit, 100, 1000, threads=1, path=path)
    assert estimate_run_time(explicit, 100, 1000, threads=1, path=path).rate == pytest.approx(4.0e6)
    assert slower.rate == pytest.approx(4.0e6 / RELATIVE_COST["implicit_viscosity"])
    assert "implicit viscosity" in slower.basis
    # a bench of the implicit scheme itself is taken as it is
    record_bench([{"threads": 1, "particles": 1000, "particle_steps_per_second": 1.0e6}],
                 scheme_of("newtonian", "tsph", "predictor_corrector", viscosity="implicit"), path)
    assert estimate_run_time(implicit, 100, 1000, threads=1, path=path).rate == pytest.approx(1.0e6)


# ---------------------------------------------------------------------------------------------
# pictures


def _walls_only_box(n: int = 40):
    import numpy as np

    g = np.linspace(0.0, 1.0, n)
    faces = []
    for axis in range(3):
        for side in (0.0, 1.0):
            a, b = np.meshgrid(g, g)
            face = np.insert(np.stack([a.ravel(), b.ravel()], axis=1), axis, side, axis=1)
            faces.append(face)
    x = np.concatenate(faces)
    return {"position": x, "velocity": np.zeros_like(x), "kind": np.ones(len(x), dtype=np.int8),
            "pressure": np.zeros(len(x)), "density": np.full(len(x), 1000.0)}


def test_preview_draws_walls_that_can_be_seen(tmp_path):
    import matplotlib.image as mpimg
    import numpy as np

    from csph.io.pictures import particle_pictures

    path = particle_pictures(_walls_only_box(), "speed", tmp_path / "walls", "walls", 1 / 39)[0]
    rgb = mpimg.imread(path)[..., :3]
    grey = rgb.max(axis=-1) - rgb.min(axis=-1) < 0.05
    # pixels of grey clearly darker than the background: the walls (the axes' labels are a small part)
    assert np.mean(grey & (rgb.mean(axis=-1) < 0.7)) > 0.05


def test_particles_at_rest_get_no_colour_bar(tmp_path, monkeypatch):
    import matplotlib.figure
    import numpy as np

    from csph.io.pictures import particle_pictures

    bars = []
    original = matplotlib.figure.Figure.colorbar
    monkeypatch.setattr(matplotlib.figure.Figure, "colorbar",
                        lambda self, *a, **k: bars.append(k.get("label")) or original(self, *a, **k))
    snap = _walls_only_box(12)
    g = np.linspace(0.3, 0.7, 6)
    fluid = np.stack(np.meshgrid(g, g, g), axis=-1).reshape(-1, 3)
    snap = {"position": np.concatenate([snap["position"], fluid]),
            "velocity": np.zeros((len(snap["position"]) + len(fluid), 3)),
            "kind": np.concatenate([snap["kind"], np.zeros(len(fluid), dtype=np.int8)]),
            "pressure": np.zeros(len(snap["position"]) + len(fluid)),
            "density": np.full(len(snap["position"]) + len(fluid), 1000.0)}
    assert len(particle_pictures(snap, "speed", tmp_path / "rest", "at rest", 0.08)) == 2
    assert bars == []
    snap["velocity"][len(snap["kind"]) - len(fluid):, 0] = np.linspace(0.0, 1.0, len(fluid))
    particle_pictures(snap, "speed", tmp_path / "moving", "moving", 0.08)
    assert bars == ["speed", "speed"]  # the 3D view and the slice
