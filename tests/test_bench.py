"""`csph bench --case / --from`: the figures of a scene's own step loop, the state a checkpoint restores, the
time split by part, refusals of bad input; and benchmarks/side_by_side.py on stand-in trees."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from csph.case_bench import PartTimer, instrument
from csph.cli import app

ROOT = Path(__file__).resolve().parents[1]
QUICKSTART = ROOT / "cases" / "quickstart.yaml"
# the coarse quick start of tests/coarse_cases.py: about 2,000 particles, most of them walls
COARSE = ["--set", f"particles.spacing={0.2 / 3!r}"]

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def figures(result) -> dict:
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout.strip().splitlines()[-1])


def assert_refused(result, *fragments):
    assert result.exit_code == 2, (result.exit_code, result.output)
    assert "Traceback" not in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    for f in fragments:
        assert f in result.stderr, (f, result.stderr)


def files_under(folder: Path) -> dict[str, float]:
    return {str(p.relative_to(folder)): p.stat().st_mtime for p in sorted(folder.rglob("*"))}


def test_case_bench_figures_are_consistent(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = figures(invoke("bench", "--case", QUICKSTART, *COARSE, "--steps", "4", "--warmup", "1"))
    assert list(tmp_path.iterdir()) == []  # nothing written
    assert r["case"] == "quickstart" and r["steps"] == 4 and r["warmup_steps"] == 1
    assert r["start_time"] == 0.0 and r["timed_from_time"] > 0.0 and r["end_time"] > r["timed_from_time"]
    assert r["steps_per_second"] == pytest.approx(r["steps"] / r["loop_seconds"])
    assert r["particle_steps_per_second"] == pytest.approx(r["steps_per_second"] * r["particles"])
    assert r["fluid_particle_steps_per_second"] == pytest.approx(r["steps_per_second"] * r["fluid"])
    assert 0 < r["fluid"] < r["particles"]  # the walls count only in the first
    assert 0 < r["bytes_per_particle"] < 1024
    # the step is the binding limit's (the last step's limits), and the box at rest is the acoustic limit's
    assert r["dt_binding"] == "acoustic" and r["dt_binding_steps"] == 4
    assert r["dt_max"] == pytest.approx(min(r["dt_limits"].values()), rel=1e-2)
    assert r["evaluations_per_step"] == 2.0
    # the parts: no viscous solver in this scheme, the others add up to the loop
    assert r["viscous_solver_share"] is None and r["viscous_solver_iterations"] is None
    assert r["pair_loops_share"] > 0.1 and r["neighbour_search_share"] > 0 and r["rest_share"] > 0
    assert r["pair_loops_share"] + r["neighbour_search_share"] + r["rest_share"] == pytest.approx(1.0)


@pytest.fixture(scope="module")
def coarse_run(tmp_path_factory):
    """The coarse quick start run to t = 0.002 s with a checkpoint every 0.001 s."""
    out = tmp_path_factory.mktemp("run") / "quickstart"
    result = invoke("run", QUICKSTART, *COARSE, "--set", "time.end=0.002", "--set", "output.checkpoint_every=0.001",
                    "--set", "output.checkpoints_kept=3", "--no-progress", "--output", out)
    assert result.exit_code == 0, result.output
    return out


def test_from_resumes_at_the_checkpoint(coarse_run):
    from csph.io.checkpoint import read_checkpoint

    checkpoints = sorted((coarse_run / "checkpoints").glob("checkpoint_*.h5"))
    assert len(checkpoints) == 2
    before = files_under(coarse_run)
    # a run folder: its latest checkpoint; --case with the same overrides is the case it ran
    r = figures(invoke("bench", "--case", QUICKSTART, *COARSE, "--from", coarse_run, "--steps", "2", "--warmup", "0"))
    latest = read_checkpoint(checkpoints[-1], load=False)
    assert r["source"] == str(checkpoints[-1])
    assert r["start_time"] == pytest.approx(float(latest["time"]), abs=0) and r["start_step"] == int(latest["step"])
    assert r["timed_from_time"] == r["start_time"]
    # a checkpoint file, an earlier one; a restart's allowed change (the integrator) applies
    r = figures(invoke("bench", "--from", checkpoints[0], "--set", "time.integrator=extrapolated_midpoint",
                       "--steps", "2", "--warmup", "1"))
    first = read_checkpoint(checkpoints[0], load=False)
    assert r["start_time"] == float(first["time"]) < float(latest["time"])
    assert r["start_step"] == int(first["step"]) and r["integrator"] == "extrapolated_midpoint"
    assert r["evaluations_per_step"] == 1.0
    assert files_under(coarse_run) == before  # the run folder is left as it was


def test_from_refuses_another_case(coarse_run):
    assert_refused(invoke("bench", "--case", QUICKSTART, "--from", coarse_run, "--steps", "2"),
                   f"--case {QUICKSTART}: the checkpoint", "ran another case", "particles.spacing", "--from alone")
    assert_refused(invoke("bench", "--from", coarse_run, "--set", "particles.spacing=0.05", "--steps", "2"),
                   "--set: the checkpoint", "particles.spacing 0.0666")


@pytest.mark.parametrize("args, fragments", [
    (["--case", "no_such_case.yaml"], ["--case no_such_case.yaml: case file not found"]),
    (["--from", "no_such_run"], ["--from no_such_run: no such file or folder", "a checkpoint file"]),
    (["--from", QUICKSTART], [f"--from {QUICKSTART}:", "does not verify"]),
    (["--from", ROOT / "cases"], [f"--from {ROOT / 'cases'}:", "not a run folder with checkpoints"]),
    (["--case", QUICKSTART, "--steps", "0"], ["--steps: expected a positive number of timed steps (got 0)"]),
    (["--case", QUICKSTART, "--steps", "-3"], ["--steps: expected a positive number", "(got -3)"]),
    (["--case", QUICKSTART, "--warmup", "-1"], ["--warmup: expected a number of untimed steps"]),
    (["--case", QUICKSTART, "--model", "xpp"], ["--model: an option of the bench box"]),
    (["--case", QUICKSTART, "--suite"], ["--suite: an option of the bench box"]),
    (["--case", QUICKSTART, "--threads", "1,2"], ["--threads: with --case or --from give one thread count"]),
    (["--set", "time.end=1"], ["--set: changes a case given with --case or --from"]),
    (["--steps", "0"], ["--steps: expected a positive number"]),
])
def test_bad_input_is_refused_without_a_traceback(args, fragments, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert_refused(invoke("bench", *args), *fragments)
    assert list(tmp_path.iterdir()) == []


def test_part_timer_counts_nested_calls_once():
    timer = PartTimer()
    inner = timer.wrap("inner", lambda: sum(range(20000)))
    outer = timer.wrap("outer", lambda: [inner() for _ in range(3)])
    outer()
    assert timer.calls == {"inner": 3, "outer": 1}
    assert timer.seconds["inner"] > 0 and timer.seconds["outer"] >= 0


class _Solver:
    def __init__(self):
        self.iterations = 0

    def solve(self, k):
        self.iterations = k
        return k


class _System:
    def __init__(self, solver=None):
        self.rates = lambda: "rates"
        if solver is not None:
            self.viscous_solver = solver

    def refresh_neighbours(self):
        return "list"


def test_instrument_times_the_solver_when_there_is_one_and_undoes_itself():
    system = _System(_Solver())
    timer = PartTimer()
    iterations, undo = instrument(system, timer)
    assert system.rates() == "rates" and system.refresh_neighbours() == "list"
    assert system.viscous_solver.solve(4) == 4 and system.viscous_solver.solve(6) == 6
    assert timer.calls == {"pair_loops": 1, "neighbour_search": 1, "viscous_solver": 2}
    assert iterations.counts == [4.0, 6.0]
    undo()
    assert "refresh_neighbours" not in vars(system) and "solve" not in vars(system.viscous_solver)
    assert system.rates() == "rates" and not hasattr(system.rates, "__wrapped__")
    system.rates(), system.refresh_neighbours(), system.viscous_solver.solve(1)
    assert timer.calls == {"pair_loops": 1, "neighbour_search": 1, "viscous_solver": 2}
    iterations, undo = instrument(_System(), PartTimer())
    assert iterations is None


FAKE_MAIN = """import json, pathlib
counter = pathlib.Path(__file__).with_name("count")
k = int(counter.read_text()) if counter.exists() else 0
counter.write_text(str(k + 1))
print("a table")
print(json.dumps({{"box": [{{"model": "newtonian", "gradient": "tsph", "threads": 1,
                            "particle_steps_per_second": {rate} * (1 + k), "loop_seconds": 2.0}}],
                  "table1": [{{"gradient": "csph", "integrator": "pc", "threads": 1, "seconds_per_step": {step}}}]}}))
"""


def test_side_by_side_takes_medians_and_ratios(tmp_path):
    trees = {}
    for name, rate, step in (("base", 1e6, 0.5), ("new", 2e6, 0.25)):
        package = tmp_path / name / "csph"
        package.mkdir(parents=True)
        (package / "__init__.py").write_text("")
        (package / "__main__.py").write_text(FAKE_MAIN.format(rate=rate, step=step))
        trees[name] = tmp_path / name
    # run from the repository's root, where `csph` would be imported from the working folder unless kept off
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "side_by_side.py"), "--base-tree", trees["base"],
                          "--new-tree", trees["new"], "--rounds", "3", "--", "bench", "--suite"],
                         cwd=ROOT, capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=""))
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout.strip().splitlines()[-1])
    rows = {(r["label"], r["figure"]): r for r in result["rows"]}
    rate = rows[("box newtonian/tsph 1 thread(s)", "particle_steps_per_second")]
    # rounds give 1, 2, 3 times the rate: the median is the second
    assert rate["kind"] == "rate" and rate["base"] == 2e6 and rate["new"] == 4e6 and rate["ratio"] == 2.0
    assert rate["base_rounds"] == [1e6, 2e6, 3e6] and rate["new_rounds"] == [2e6, 4e6, 6e6]
    step = rows[("table1 csph/pc 1 thread(s)", "seconds_per_step")]
    assert step["kind"] == "time" and step["ratio"] == 0.5
    assert (trees["base"] / "csph" / "count").read_text() == "3" == (trees["new"] / "csph" / "count").read_text()
    assert "round 3/3: new" in out.stdout


def test_side_by_side_reports_a_failing_command(tmp_path):
    package = tmp_path / "tree" / "csph"
    package.mkdir(parents=True)
    (package / "__init__.py").write_text("")
    (package / "__main__.py").write_text("import sys; print('no json'); sys.exit(0)")
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "side_by_side.py"), "--base-tree",
                          package.parent, "--new-tree", package.parent, "--", "bench"],
                         capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode != 0 and "did not print a JSON line last" in out.stderr
