"""`csph run` end to end on a tiny 2D tank: the run folder as docs/output-format.md describes it."""

from __future__ import annotations

import re
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from csph.case.loader import load_case
from csph.cli import app
from csph.io.diagnostics import read_diagnostics
from csph.io.output import MARKER, write_marker

ROOT = Path(__file__).resolve().parents[1]
OUTPUT_DOC = ROOT / "docs" / "output-format.md"

# A water layer in an open box: 2D, 0.025 m spacing, some 250 particles, a handful of steps.
TINY = """\
name: tiny
dimension: 2
particles: {spacing: 0.025, smoothing_ratio: 1.3}
fluid: {density: 1000.0, kinematic_viscosity: 1.0e-6}
equation_of_state: {form: linear, sound_speed: 20.0}
time: {end: 2.0e-3}
body_force: [0.0, -9.81]
walls:
  - {type: box, min: [0.0, 0.0], max: [0.4, 0.3], open: [+y]}
fluid_blocks:
  - {min: [0.0, 0.0], max: [0.4, 0.125], hydrostatic: true}
output: {every: 1.0e-3, diagnostics_every: 5.0e-4}
"""
SNAPSHOT_TIMES = [0.0, 1.0e-3, 2.0e-3]
DIAGNOSTICS_TIMES = [0.0, 5.0e-4, 1.0e-3, 1.5e-3, 2.0e-3]
PROGRESS_LINE = re.compile(r"^step \d+ +t = \S+ / \S+ s +dt = ", re.M)

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def assert_ok(result):
    assert result.exit_code == 0, (result.exit_code, result.output, result.exception)
    assert result.exception is None


# ---------------------------------------------------------------------------------------------
# what docs/output-format.md promises, read from the document itself


def _doc_table_rows(prefix: str) -> list[list[str]]:
    rows = []
    for line in OUTPUT_DOC.read_text().splitlines():
        if line.startswith(prefix):
            rows.append([cell.strip().strip("`") for cell in line.strip().strip("|").split("|")])
    return rows


def documented_datasets() -> dict[str, tuple[str, str, str]]:
    """{name: (dtype, shape, unit)} from the datasets table."""
    return {row[0].removeprefix("/particles/"): (row[1], row[2], row[3])
            for row in _doc_table_rows("| `/particles/")}


def documented_header() -> list[str]:
    text = OUTPUT_DOC.read_text()
    match = re.search(r"The header line[^`]*? is\s*```\n(.*?)\n```", text, re.S)
    assert match, "docs/output-format.md lost the diagnostics header block"
    return match.group(1).strip().split(",")


def documented_columns() -> list[str]:
    return [row[0] for row in _doc_table_rows("| `") if row[0] and row[1].split(" (")[0] in {"-", "s", "J", "m/s", "kg m/s", "m^3"}]


FILE_ATTRIBUTES = {"time": float, "step": int, "dt": float, "time_unit": str, "dt_unit": str, "dimension": int,
                   "case": str, "csph_version": str}


def test_documented_layout_is_complete():
    datasets = documented_datasets()
    assert set(datasets) == {"id", "kind", "position", "velocity", "density", "pressure", "mass"}
    header = documented_header()
    assert [h.split(" [")[0] for h in header] == [c.split(" [")[0] for c in documented_columns()]
    for needed in ("step", "time [s]", "dt [s]", "n_fluid", "n_wall", "n_inlet_reserve", "kinetic_energy [J]",
                   "max_speed [m/s]", "max_density_error"):
        assert needed in header


# ---------------------------------------------------------------------------------------------
# one run shared by the read-only checks


@pytest.fixture(scope="module")
def case_path(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("case") / "tiny.yaml"
    path.write_text(TINY)
    return path


@pytest.fixture(scope="module")
def run_dir(case_path, tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "tiny-run"
    result = invoke("run", case_path, "--output", out)
    assert_ok(result)
    return out, result


def test_exit_zero_and_summary(run_dir):
    out, result = run_dir
    assert "finished:" in result.stdout and str(out) in result.stdout
    assert sorted(p.name for p in out.iterdir()) == ["case.yaml", "checkpoints", "csph-folder.json", "diagnostics.csv",
                                                     "run.log", "snapshots"]
    assert len(list((out / "checkpoints").glob("checkpoint_*.h5"))) == 1  # the last state


def test_plain_progress_lines_when_not_a_terminal(run_dir):
    _, result = run_dir
    lines = PROGRESS_LINE.findall(result.stderr)
    assert lines, result.stderr
    assert "particles" in result.stderr and "steps/s" in result.stderr and "ETA" in result.stderr
    assert "\x1b[" not in result.output  # no terminal control codes


def test_progress_counts_rate_and_eta_from_where_this_process_started(monkeypatch):
    """After a restart at step 100, t = 0.5 s, 10 more steps to t = 0.75 s in 100 s are 0.1 steps/s (not
    1.1), and the 0.25 s left take another 100 s (not 33); the particle count follows the run."""
    import io

    from csph.io import progress

    clock = iter([1000.0, 1100.0])
    monkeypatch.setattr(progress._time, "perf_counter", lambda: next(clock))
    out = io.StringIO()
    bar = progress.Progress(1.0, 50, stream=out, start_step=100, start_time=0.5)
    bar.update(110, 0.75, 1e-3, force=True, particles=64)
    line = out.getvalue()
    assert "0.1 steps/s" in line and "ETA 1:40" in line and "particles 64" in line, line


def test_progress_eta_leaves_out_the_first_step_which_compiles(monkeypatch):
    """The first step took 30 s (compilation); the next 10 took 1 s to go from t = 1 ms to 11 ms of 1 s:
    10 steps/s and 99 s left, not the 46 minutes that counting the first step would give."""
    import io

    from csph.io import progress

    clock = iter([1000.0, 1030.0, 1031.0])
    monkeypatch.setattr(progress._time, "perf_counter", lambda: next(clock))
    out = io.StringIO()
    bar = progress.Progress(1.0, 50, stream=out)
    bar.update(1, 1e-3, 1e-3)
    assert out.getvalue() == ""  # nothing measured yet: no line with an ETA of the first step
    bar.update(11, 0.011, 1e-3, force=True)
    line = out.getvalue()
    assert "10.0 steps/s" in line and "ETA 1:39" in line, line


def test_no_progress_prints_no_progress_lines(case_path, tmp_path):
    result = invoke("run", case_path, "--output", tmp_path / "out", "--no-progress", "--set", "time.max_steps=1")
    assert_ok(result)
    assert not PROGRESS_LINE.search(result.output)


def test_case_yaml_loads_back_equal(run_dir, case_path):
    out, _ = run_dir
    written = load_case(out / "case.yaml")
    assert written.case == load_case(case_path).case
    assert "# overrides: none" in (out / "case.yaml").read_text()


def test_case_yaml_carries_overrides(case_path, tmp_path):
    sets = ("time.max_steps=2", "fluid.kinematic_viscosity=2e-6")
    args = [a for s in sets for a in ("--set", s)]
    out = tmp_path / "out"
    assert_ok(invoke("run", case_path, "--output", out, *args))
    written = load_case(out / "case.yaml")
    assert written.case == load_case(case_path, sets).case
    assert written.case.fluid.kinematic_viscosity == 2e-6
    assert "--set time.max_steps=2" in (out / "case.yaml").read_text()


def test_diagnostics_columns_and_rows(run_dir):
    out, _ = run_dir
    header = (out / "diagnostics.csv").read_text().splitlines()[0].split(",")
    assert header == documented_header()
    d = read_diagnostics(out / "diagnostics.csv")
    np.testing.assert_allclose(d["time"], DIAGNOSTICS_TIMES, rtol=1e-9, atol=1e-15)
    assert d["step"][0] == 0 and np.all(np.diff(d["step"]) >= 1)
    assert np.all(d["dt"] > 0)
    assert np.all(d["n_fluid"] == d["n_fluid"][0]) and d["n_fluid"][0] > 0
    assert np.all(d["n_wall"] > 0) and np.all(d["n_inlet_reserve"] == 0)
    assert d["kinetic_energy"][0] == 0.0 and np.all(d["kinetic_energy"][1:] > 0)  # released from rest under gravity
    assert np.all(d["max_speed"] >= 0) and np.all(d["max_density_error"] < 0.05)
    assert np.all(d["momentum_z"] == 0.0)  # 2D
    assert np.all(np.diff(d["wall_seconds"]) >= 0)


def test_snapshots_layout(run_dir):
    out, _ = run_dir
    files = sorted((out / "snapshots").iterdir())
    assert [f.name for f in files] == [f"snapshot_{k:06d}.h5" for k in range(len(SNAPSHOT_TIMES))]
    documented = documented_datasets()
    diag = read_diagnostics(out / "diagnostics.csv")
    n_total = None
    for path, t_expected in zip(files, SNAPSHOT_TIMES):
        with h5py.File(path, "r") as f:
            for name, kind in FILE_ATTRIBUTES.items():
                assert name in f.attrs, (path.name, name)
                value = f.attrs[name]
                assert isinstance(value.item() if isinstance(value, np.generic) else value, kind), (name, value)
            assert f.attrs["time_unit"] == "s" and f.attrs["dt_unit"] == "s"
            assert f.attrs["dimension"] == 2 and f.attrs["case"] == "tiny"
            assert f.attrs["time"] == pytest.approx(t_expected, rel=1e-9, abs=1e-15)
            assert f.attrs["dt"] > 0
            row = int(np.argmin(np.abs(diag["time"] - f.attrs["time"])))
            assert diag["step"][row] == f.attrs["step"]

            g = f["particles"]
            assert set(g) == set(documented)
            n = g["id"].shape[0]
            n_total = n if n_total is None else n_total
            assert n == n_total
            for name, (dtype, shape, unit) in documented.items():
                ds = g[name]
                assert ds.dtype == np.dtype(dtype), (name, ds.dtype)
                assert ds.shape == ((n,) if shape == "(N,)" else (n, 2)), (name, ds.shape, shape)
                assert ds.attrs["unit"] == unit, (name, ds.attrs["unit"])
                assert ds.attrs["description"]
            ids = g["id"][...]
            kind = g["kind"][...]
            assert np.array_equal(np.sort(ids), np.arange(n))
            assert set(np.unique(kind)) <= {0, 1, 2}
            assert np.count_nonzero(kind == 0) == diag["n_fluid"][row]
            assert np.count_nonzero(kind == 1) == diag["n_wall"][row]
            assert np.all(g["mass"][...] > 0) and np.all(g["density"][...] > 0)
            assert np.all(np.isfinite(g["position"][...])) and np.all(np.isfinite(g["pressure"][...]))
            walls = kind == 1
            assert np.all(g["velocity"][...][walls] == 0.0)
    assert 150 <= n_total <= 400


def test_run_log(run_dir):
    out, _ = run_dir
    log = (out / "run.log").read_text()
    assert "case tiny" in log and "finished:" in log
    assert log.count("snapshot_0") == len(SNAPSHOT_TIMES)
    assert "ERROR" not in log


def test_case_warnings_go_into_the_log(case_path, tmp_path):
    from csph.case.loader import load_case
    from csph.engine.run import run_case

    out = run_case(load_case(case_path, ["time.max_steps=1"]), tmp_path / "out", progress=False,
                   warnings=["equation_of_state.sound_speed: Mach number 0.3 (test)"])
    assert "WARNING equation_of_state.sound_speed: Mach number 0.3 (test)" in (out / "run.log").read_text()


def test_max_steps_ends_with_a_snapshot(case_path, tmp_path):
    out = tmp_path / "out"
    assert_ok(invoke("run", case_path, "--output", out, "--set", "time.max_steps=2"))
    d = read_diagnostics(out / "diagnostics.csv")
    assert d["step"][-1] == 2 and d["time"][-1] < 2.0e-3
    last = sorted((out / "snapshots").iterdir())[-1]
    with h5py.File(last, "r") as f:
        assert f.attrs["step"] == 2 and f.attrs["time"] == pytest.approx(d["time"][-1])
    assert "time.max_steps = 2" in (out / "run.log").read_text()


# ---------------------------------------------------------------------------------------------
# the output folder is never overwritten by surprise


def _fingerprint(folder: Path) -> dict[str, tuple[bytes, int]]:
    return {str(p.relative_to(folder)): (p.read_bytes(), p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if p.is_file()}


def test_refuses_non_empty_folder_and_keeps_it(case_path, tmp_path):
    out = tmp_path / "out"
    assert_ok(invoke("run", case_path, "--output", out, "--set", "time.max_steps=1"))
    before = _fingerprint(out)
    assert "case.yaml" in before and "diagnostics.csv" in before
    result = invoke("run", case_path, "--output", out)
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    assert "not empty" in result.stderr and "--overwrite" in result.stderr and str(out) in result.stderr
    assert _fingerprint(out) == before


def test_refuses_a_folder_holding_any_file(case_path, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    result = invoke("run", case_path, "--output", out)
    assert result.exit_code == 2
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]


def test_runs_into_an_empty_existing_folder(case_path, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    assert_ok(invoke("run", case_path, "--output", out, "--set", "time.max_steps=1"))
    assert (out / "case.yaml").is_file()


def test_overwrite_replaces(case_path, tmp_path):
    out = tmp_path / "out"
    assert_ok(invoke("run", case_path, "--output", out, "--set", "time.max_steps=2"))
    (out / "crash_step_000000099.h5").write_bytes(b"from an earlier run")
    (out / "snapshots" / "snapshot_000099.h5").write_bytes(b"not a snapshot")
    result = invoke("run", case_path, "--output", out, "--overwrite", "--set", "time.end=1e-3")
    assert_ok(result)
    assert not (out / "crash_step_000000099.h5").exists()
    assert sorted(p.name for p in (out / "snapshots").iterdir()) == ["snapshot_000000.h5", "snapshot_000001.h5"]
    assert load_case(out / "case.yaml").case.time.end == 1e-3
    assert load_case(out / "case.yaml").case.time.max_steps is None
    d = read_diagnostics(out / "diagnostics.csv")
    assert d["time"][-1] == pytest.approx(1e-3)


def _one_paragraph_refusal(result):
    assert result.exit_code == 2, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    assert "Traceback" not in result.output
    message = result.stderr.strip()
    assert message and "\n" not in message and "nothing was deleted" in message
    return message


def test_overwrite_refuses_a_folder_csph_did_not_write(case_path, tmp_path):
    out = tmp_path / "notes"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    (out / "other.yaml").write_text("name: other")
    (out / "data").mkdir()
    (out / "data" / "table.csv").write_text("1,2")
    before = _fingerprint(out)
    message = _one_paragraph_refusal(invoke("run", case_path, "--output", out, "--overwrite",
                                            "--set", "time.max_steps=1"))
    assert "not a folder csph wrote" in message and "notes.txt" in message and "--output DIR" in message
    assert _fingerprint(out) == before


def test_overwrite_never_empties_the_folder_holding_the_case_being_run(tmp_path, monkeypatch):
    """csph run mycase.yaml --output . --overwrite, in the folder with the case file and the notes."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mycase.yaml").write_text(TINY)
    (tmp_path / "notes.txt").write_text("mine")
    before = _fingerprint(tmp_path)
    message = _one_paragraph_refusal(invoke("run", "mycase.yaml", "--output", ".", "--overwrite",
                                            "--set", "time.max_steps=1"))
    assert "the case file mycase.yaml lies inside" in message
    assert _fingerprint(tmp_path) == before


def test_overwrite_keeps_the_case_file_of_a_run_folder_when_it_is_the_case_being_run(case_path, tmp_path):
    out = tmp_path / "out"
    assert_ok(invoke("run", case_path, "--output", out, "--set", "time.max_steps=1"))
    before = _fingerprint(out)
    message = _one_paragraph_refusal(invoke("run", out / "case.yaml", "--output", out, "--overwrite"))
    assert "case file" in message
    assert _fingerprint(out) == before


def test_overwrite_refuses_a_run_folder_that_also_holds_other_files(case_path, tmp_path):
    out = tmp_path / "out"
    assert_ok(invoke("run", case_path, "--output", out, "--set", "time.max_steps=1"))
    (out / "analysis.py").write_text("print('mine')")
    (out / "snapshots" / "notes.md").write_text("mine")
    before = _fingerprint(out)
    message = _one_paragraph_refusal(invoke("run", case_path, "--output", out, "--overwrite"))
    assert "written by csph run" in message and "analysis.py" in message and "snapshots/notes.md" in message
    assert _fingerprint(out) == before


def test_run_folder_carries_a_marker_naming_csph(run_dir):
    import json

    from csph import __version__

    out, _ = run_dir
    marker = json.loads((out / MARKER).read_text())
    assert marker["written_by"] == "csph run" and marker["kind"] == "run"
    assert marker["csph_version"] == __version__ and marker["created"]


def test_overwrite_replaces_an_unmarked_run_folder_laid_out_as_csph_writes_it(case_path, tmp_path):
    """A run folder from before the marker: case.yaml, run.log (begun as csph begins it), snapshots/ and
    checkpoints/ with csph's file names, and nothing else."""
    out = tmp_path / "out"
    assert_ok(invoke("run", case_path, "--output", out, "--set", "time.max_steps=1"))
    (out / MARKER).unlink()
    assert_ok(invoke("run", case_path, "--output", out, "--overwrite", "--set", "time.max_steps=2"))
    assert (out / MARKER).is_file()
    assert load_case(out / "case.yaml").case.time.max_steps == 2

    # the same layout with a run.log that csph did not begin is not taken for csph's
    (out / MARKER).unlink()
    (out / "run.log").write_text("my own log\n")
    before = _fingerprint(out)
    message = _one_paragraph_refusal(invoke("run", case_path, "--output", out, "--overwrite"))
    assert "not a folder csph wrote" in message
    assert _fingerprint(out) == before


def test_run_writes_beside_the_preview_of_its_case(case_path, tmp_path, monkeypatch):
    """csph preview CASE, then csph run CASE: the preview (runs/NAME/preview) is no earlier result to
    refuse, and the run keeps it, also with --overwrite."""
    monkeypatch.chdir(tmp_path)
    assert_ok(invoke("preview", case_path))
    preview = tmp_path / "runs" / "tiny" / "preview"
    pictures = _fingerprint(preview)
    assert_ok(invoke("run", case_path, "--set", "time.max_steps=1"))
    assert (tmp_path / "runs" / "tiny" / "case.yaml").is_file() and _fingerprint(preview) == pictures
    assert_ok(invoke("run", case_path, "--overwrite", "--set", "time.max_steps=1"))
    assert _fingerprint(preview) == pictures


def test_setup_and_compilation_time_is_printed_before_the_steps(case_path, tmp_path):
    result = invoke("run", case_path, "--output", tmp_path / "out", "--no-progress", "--set", "time.max_steps=1")
    assert_ok(result)
    match = re.search(r"^set-up and compilation took (\d+\.\d) s; stepping (\d+) particles to t = 0\.002 s$",
                      result.stdout, re.M)
    assert match, result.stdout
    logged = re.search(r"set-up and compilation (\d+\.\d+) s", (tmp_path / "out" / "run.log").read_text())
    assert float(match.group(1)) == pytest.approx(float(logged.group(1)), abs=0.051)
    assert result.stdout.index("set-up and compilation") < result.stdout.index("finished:")


def test_default_output_folder(case_path, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert_ok(invoke("run", case_path, "--set", "time.max_steps=1"))
    assert (tmp_path / "runs" / "tiny" / "case.yaml").is_file()
    assert (tmp_path / "runs" / "tiny" / "snapshots" / "snapshot_000000.h5").is_file()


def test_engine_failure_at_set_up_leaves_no_folder(case_path, tmp_path, monkeypatch):
    import csph.engine.run as run_module
    from csph.errors import SimulationError

    def broken(case, comm=None):
        raise SimulationError("the state became non-finite at step 0")

    monkeypatch.setattr(run_module, "Simulation", broken)
    out = tmp_path / "out"
    result = invoke("run", case_path, "--output", out)
    assert result.exit_code == 3 and "non-finite" in result.stderr
    assert not out.exists()

    out.mkdir()
    write_marker(out, "run")  # a run folder csph wrote, which --overwrite may replace
    (out / "case.yaml").write_text("kept")
    result = invoke("run", case_path, "--output", out, "--overwrite")
    assert result.exit_code == 3
    assert sorted(p.name for p in out.iterdir()) == ["case.yaml", MARKER] and (out / "case.yaml").read_text() == "kept"


def test_a_fault_in_csph_is_one_paragraph_with_exit_code_4_recorded_in_the_run_log(case_path, tmp_path, monkeypatch):
    """An exception no check anticipated (here planted in the step) ends the run with exit code 4 and one
    paragraph saying where it stopped, no traceback unless asked for; run.log holds the traceback and csph info
    reports the run as failed."""
    from csph.engine.simulation import Simulation

    step = Simulation.step

    def failing(self, dt_max=None):
        if self.step_count == 2:
            raise RuntimeError("a fault planted in the step")
        return step(self, dt_max)

    monkeypatch.setattr(Simulation, "step", failing)
    monkeypatch.delenv("CSPH_DEBUG", raising=False)
    out = tmp_path / "out"
    result = invoke("run", case_path, "--output", out, "--no-progress")
    assert result.exit_code == 4, result.output
    assert "Traceback" not in result.output
    assert "internal error at step 2, t = " in result.stderr and "RuntimeError: a fault planted" in result.stderr
    log = (out / "run.log").read_text()
    assert "ERROR run stopped: csph: internal error at step 2" in log and "| Traceback" in log
    info = invoke("info", out)
    assert info.exit_code == 0 and "status: failed: csph: internal error at step 2" in info.output

    # asked for, the traceback comes too: --debug or CSPH_DEBUG
    result = invoke("--debug", "run", case_path, "--output", tmp_path / "debug", "--no-progress")
    assert result.exit_code == 4 and "Traceback" in result.stderr and "a fault planted" in result.stderr
    monkeypatch.setenv("CSPH_DEBUG", "1")
    result = invoke("run", case_path, "--output", tmp_path / "env", "--no-progress")
    assert result.exit_code == 4 and "Traceback" in result.stderr


def test_a_fault_in_csph_at_set_up_is_one_paragraph_with_exit_code_4(case_path, tmp_path, monkeypatch):
    import csph.engine.run as run_module

    def broken(case, comm=None):
        raise ZeroDivisionError("a fault planted in the set-up")

    monkeypatch.setattr(run_module, "Simulation", broken)
    monkeypatch.delenv("CSPH_DEBUG", raising=False)
    result = invoke("run", case_path, "--output", tmp_path / "out")
    assert result.exit_code == 4 and "Traceback" not in result.output
    assert "internal error: ZeroDivisionError: a fault planted in the set-up (in test_run.py" in result.stderr
    assert not (tmp_path / "out").exists()


def test_output_format_examples_run(run_dir):
    """The Python examples in docs/output-format.md work on a real run folder."""
    out, _ = run_dir
    blocks = re.findall(r"```python\n(.*?)```", OUTPUT_DOC.read_text(), re.S)
    assert len(blocks) >= 2
    for code in blocks:
        assert "runs/dam_break" in code
        code = code.replace("runs/dam_break", out.as_posix()).replace("snapshot_000010", "snapshot_000001")
        exec(compile(code, str(OUTPUT_DOC), "exec"), {})


def test_case_the_engine_refuses_leaves_no_folder(tmp_path):
    """A periodic axis too short for the neighbour search is refused by the case checks: exit 2, nothing written."""
    case = tmp_path / "short.yaml"
    case.write_text(TINY.replace("name: tiny", "name: short").replace(
        "walls:\n  - {type: box, min: [0.0, 0.0], max: [0.4, 0.3], open: [+y]}\n",
        "domain: {min: [0.0, 0.0], max: [0.1, 0.3], periodic: [true, false]}\n"
        "walls:\n  - {type: plane, point: [0.0, 0.0], normal: [0.0, 1.0]}\n").replace(
        "max: [0.4, 0.125]", "max: [0.1, 0.125]"))
    out = tmp_path / "out"
    result = invoke("run", case, "--output", out)
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output and "shorter than three neighbour-search radii" in result.stderr
    assert not out.exists()


def test_csph_criterion_that_leaves_no_interior_particle_is_a_case_error(tmp_path):
    """A fluid layer two particles deep on a wall has no interior particle under walls_are_boundary."""
    case = tmp_path / "thin.yaml"
    case.write_text(TINY.replace("name: tiny", "name: thin").replace("max: [0.4, 0.125]", "max: [0.4, 0.05]")
                    + "scheme: {gradient: csph}\n")
    out = tmp_path / "out"
    result = invoke("run", case, "--output", out)
    assert result.exit_code == 2, result.output
    assert "scheme.csph: with scheme.gradient = csph no fluid particle passes the interior criterion" in result.stderr
    assert "Traceback" not in result.output and not out.exists()
