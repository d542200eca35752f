"""Checkpoints: a run interrupted and restored continues bit for bit; damaged or changed files are refused."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from csph.case.loader import load_case
from csph.engine.simulation import Simulation
from csph.engine.restore import restore_simulation
from csph.io.checkpoint import CheckpointError, read_checkpoint, write_checkpoint
from tests.helpers import loaded, slot_case

CASES = Path(__file__).resolve().parents[1] / "cases"


def by_id(sim):
    s = sim.state
    order = np.argsort(s.id[: s.n_owned])
    return {name: getattr(s, name)[order] for name in ("position", "velocity", "density", "kind", "mass")}


@pytest.mark.parametrize("which", ["slot_inlet", "slot_inlet_float32", "slot_inlet_extrapolated", "slot_inlet_implicit",
                                   "xpp_csph_channel", "xpp_csph_channel_log_conformation",
                                   "xpp_csph_channel_extrapolated", "xpp_csph_channel_implicit", "moving_gate"])
def test_restored_run_is_bit_identical(tmp_path, which):
    if which.startswith("slot_inlet"):
        data = slot_case()  # inflow appends particles and turns reserves into fluid
        if which.endswith("float32"):
            data.setdefault("scheme", {})["precision"] = "float32"
        if which.endswith("extrapolated"):
            data["time"]["integrator"] = "extrapolated_midpoint"  # its rate history crosses the checkpoint
        if which.endswith("implicit"):
            data["time"]["viscosity"] = "implicit"  # the solves restart from the same guesses
        case = loaded(data).case
    elif which == "moving_gate":
        # the gate starts and stops after the checkpoint (60 steps are about 3 ms)
        case = load_case(CASES / "dam_break_gate.yaml", ["particles.spacing=2.8575e-3",
                                                         "walls.1.motion={velocity: [0.0, 2.0], start: 0.0018, end: 0.0025}"]).case
    else:
        form = "log_conformation" if which.endswith("log_conformation") else "direct"
        integrator = "extrapolated_midpoint" if which.endswith(("extrapolated", "implicit")) else "predictor_corrector"
        # the implicit one: the stress form's operator, with the extrapolated midpoint
        viscosity = ["time.viscosity=implicit", "scheme.viscous_form=stress"] if which.endswith("implicit") else []
        case = load_case(CASES / "poiseuille_xpp.yaml", ["particles.spacing=1e-4", "domain.max=[1.2e-3, 1.0e-3]",
                                                         "fluid_blocks.0.max=[1.2e-3, 1.0e-3]",
                                                         "scheme.particle_shifting.form=fickian",
                                                         f"scheme.polymer_stress_form={form}",
                                                         f"time.integrator={integrator}", *viscosity]).case
    # 200 steps of the slot (3 ms) hold two layer releases with their top-ups, across the checkpoint
    steps = 200 if which.startswith("slot_inlet") else 60
    if which == "moving_gate":
        assert Simulation(case).dt * steps > 0.0025 > 0.0018 > Simulation(case).dt * steps / 2
    straight = Simulation(case)
    for _ in range(steps):
        straight.step()
    first = Simulation(case)
    for _ in range(steps // 2):
        first.step()
    path = write_checkpoint(tmp_path / "checkpoint.h5", first, "name: x\n")
    assert not (tmp_path / "checkpoint.h5.tmp").exists()
    resumed = restore_simulation(read_checkpoint(path), case)
    assert resumed.step_count == steps // 2 and resumed.time == first.time
    assert resumed.state.velocity.dtype == first.state.velocity.dtype
    for _ in range(steps - steps // 2):
        resumed.step()
    assert resumed.time == straight.time and resumed.step_count == straight.step_count
    a, b = by_id(straight), by_id(resumed)
    for name in a:
        assert np.array_equal(a[name], b[name]), name
    if which.startswith("xpp_csph_channel"):
        s1, s2 = straight.state, resumed.state
        assert np.array_equal(s1.polymer_stress[np.argsort(s1.id)], s2.polymer_stress[np.argsort(s2.id)])
        assert np.abs(s1.polymer_stress).max() > 0
    elif which == "moving_gate":
        # the gate rose 2 m/s x 0.7 ms after the checkpoint (to within a step's travel at each switch)
        rise = (straight.state.position[straight.state.wall_motion == 0, 1].mean()
                - first.state.position[first.state.wall_motion == 0, 1].mean())
        assert abs(rise - 2.0 * 0.0007) < 2.0 * 2 * straight.dt
    else:
        assert resumed.inflow.injected_volumes() == straight.inflow.injected_volumes() != [0.0]
        assert straight.state.n > first.state.n  # particles were added after the checkpoint


@pytest.mark.parametrize("written_by, restarted_with", [("extrapolated_midpoint", "predictor_corrector"),
                                                         ("predictor_corrector", "extrapolated_midpoint")])
def test_a_restart_may_change_the_integrator(tmp_path, written_by, restarted_with):
    """The predictor-corrector restarting from the extrapolated midpoint's checkpoint evaluates the rates of
    the state it reads (the file holds a midpoint's); the other way round the predictor-corrector's rates are
    the state's, and the extrapolated midpoint's first step takes them as they are."""
    def case_of(integrator):
        data = slot_case()
        data["time"]["integrator"] = integrator
        return loaded(data).case

    first = Simulation(case_of(written_by))
    for _ in range(30):
        first.step()
    path = write_checkpoint(tmp_path / "checkpoint.h5", first, "name: x\n")
    resumed = restore_simulation(read_checkpoint(path), case_of(restarted_with))
    s = resumed.state
    rates = s.acceleration[: s.n_owned].copy(), s.density_rate[: s.n_owned].copy()
    resumed.system.evaluate()
    fresh = s.acceleration[: s.n_owned], s.density_rate[: s.n_owned]
    fluid = s.kind[: s.n_owned] == 0
    assert np.array_equal(rates[0][fluid], fresh[0][fluid]) and np.array_equal(rates[1][fluid], fresh[1][fluid])
    if restarted_with == "extrapolated_midpoint":
        assert resumed.integrator.history_age is None and resumed.integrator.rate_age == 0.0
    for _ in range(30):
        resumed.step()
    assert resumed.step_count == 60 and np.all(np.isfinite(s.velocity))


def test_a_damaged_checkpoint_is_refused(tmp_path):
    sim = Simulation(loaded(slot_case()).case)
    path = write_checkpoint(tmp_path / "c.h5", sim, "name: x\n")
    with h5py.File(path, "r+") as f:
        f["state/velocity"][0, 0] += 1.0  # one flipped value
    with pytest.raises(CheckpointError, match="dataset state/velocity does not match its checksum"):
        read_checkpoint(path)
    (tmp_path / "junk.h5").write_bytes(b"not hdf5")
    with pytest.raises(CheckpointError, match="not a readable HDF5 checkpoint"):
        read_checkpoint(tmp_path / "junk.h5")


class OneRank:
    """A communicator of one rank that the parallel writers take for MPI: gathers and broadcasts of one
    value, and rank 0's own rows as the only share."""

    whole_state, rank, size = False, 0, 1

    def gather(self, value, root=0):
        return [value]

    def allgather(self, value):
        return [value]

    def bcast(self, value):
        return value

    def rows_in_turn(self, rows):
        yield rows

    def open_collective_h5(self, path, **options):
        return h5py.File(path, "w", driver="mpio", comm=self, **options)


@pytest.mark.parametrize("writer", ["serial", "rank 0", "mpio"])
def test_each_writer_checksums_every_attribute_and_dataset(tmp_path, monkeypatch, writer):
    """The rank-0 writer (checksums as the shares go by) and the mpio writer (rank 0 reads the file back)
    write the checksum header as the serial one does: the file verifies, holds the state, and a changed
    attribute is refused. The mpio driver is stood in for by the default one, on one rank."""
    from csph.io import checkpoint

    sim = Simulation(loaded(slot_case()).case)
    for _ in range(3):
        sim.step()
    path = tmp_path / "c.h5"
    if writer == "serial":
        write_checkpoint(path, sim, "name: x\n")
    else:
        sim.system.comm = OneRank()
        opened = h5py.File
        monkeypatch.setattr(h5py, "File", lambda name, mode="r", driver=None, comm=None, **kw: opened(name, mode, **kw))
        monkeypatch.setattr(checkpoint, "mpio_available", lambda comm: writer == "mpio")
        write_checkpoint(path, sim, "name: x\n")
        monkeypatch.undo()
    data = read_checkpoint(path)
    assert data["writer"] == {"serial": checkpoint.WRITER_SERIAL, "rank 0": checkpoint.WRITER_RANK0,
                              "mpio": checkpoint.WRITER_MPIO}[writer]
    n = sim.state.n_owned
    for name in sim.state.row_names():  # bytes: the start-of-step copies are uninitialised before a step
        assert data["state"][name][:n].tobytes() == getattr(sim.state, name)[:n].tobytes(), name
    with h5py.File(path, "r+") as f:
        f.attrs["step"] = f.attrs["step"] + 1
    with pytest.raises(CheckpointError, match="its HDF5 metadata does not match its checksum"):
        read_checkpoint(path, load=False)


def test_csph_restart_continues_a_run_bit_for_bit(tmp_path):
    """A run stopped at 2 ms and restarted to 4 ms writes the same snapshots, bit for bit, as one run to 4 ms;
    diagnostics rows agree but for the wall clock; a change the restart may not make is refused."""
    import yaml
    from typer.testing import CliRunner

    from csph.cli import app
    from csph.io.diagnostics import read_diagnostics

    data = slot_case()
    data["time"] = {"end": 0.004}
    data["output"] = {"every": 0.001, "checkpoint_every": 0.002}
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(data))
    runner = CliRunner()
    whole, part = tmp_path / "whole", tmp_path / "part"
    assert runner.invoke(app, ["run", str(case), "-o", str(whole), "--no-progress"]).exit_code == 0
    r = runner.invoke(app, ["run", str(case), "-o", str(part), "--no-progress", "--set", "time.end=0.002"])
    assert r.exit_code == 0, r.output
    refused = runner.invoke(app, ["restart", str(part), "--set", "particles.spacing=0.002"])
    assert refused.exit_code == 2 and "may change only" in refused.output and "particles.spacing" in refused.output
    r = runner.invoke(app, ["restart", str(part), "--set", "time.end=0.004", "--no-progress"])
    assert r.exit_code == 0, r.output
    a = sorted((whole / "snapshots").glob("*.h5"))
    b = sorted((part / "snapshots").glob("*.h5"))
    assert [p.name for p in a] == [p.name for p in b] and len(a) == 5
    for pa, pb in zip(a, b):
        with h5py.File(pa) as fa, h5py.File(pb) as fb:
            for name in fa["particles"]:
                assert np.array_equal(fa["particles"][name][()], fb["particles"][name][()]), (pa.name, name)
            assert fa.attrs["time"] == fb.attrs["time"] and fa.attrs["step"] == fb.attrs["step"]
    da, db = read_diagnostics(whole / "diagnostics.csv"), read_diagnostics(part / "diagnostics.csv")
    for name in da:
        if name != "wall_seconds":
            assert np.array_equal(da[name], db[name]), name
    # the latest checkpoints are kept (2 by default), the oldest removed
    assert len(list((part / "checkpoints").glob("checkpoint_*.h5"))) == 2
    # the integrator may change on restart (test_a_restart_may_change_the_integrator has the rates)
    r = runner.invoke(app, ["restart", str(part), "--set", "time.end=0.005", "--set",
                            "time.integrator=extrapolated_midpoint", "--no-progress"])
    assert r.exit_code == 0, r.output
    newest = sorted((part / "checkpoints").glob("checkpoint_*.h5"))[-1]
    assert "integrator: extrapolated_midpoint" in read_checkpoint(newest, load=False)["case_yaml"]


def _slot_case_file(tmp_path, end):
    import yaml

    data = slot_case()
    data["time"] = {"end": end}
    data["output"] = {"every": 0.001}
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(data))
    return case


def test_max_wall_time_stops_with_a_checkpoint_and_restart_finishes_the_same_run(tmp_path):
    from typer.testing import CliRunner

    from csph.cli import app

    case = _slot_case_file(tmp_path, 0.002)
    runner = CliRunner()
    whole, part = tmp_path / "whole", tmp_path / "part"
    assert runner.invoke(app, ["run", str(case), "-o", str(whole), "--no-progress"]).exit_code == 0
    r = runner.invoke(app, ["run", str(case), "-o", str(part), "--no-progress", "--max-wall-time", "0"])
    assert r.exit_code == 0, r.output
    assert "stopped by the wall-time limit" in r.output and f"csph restart {part}" in r.output
    assert len(list((part / "checkpoints").glob("*.h5"))) == 1
    r = runner.invoke(app, ["restart", str(part), "--no-progress"])
    assert r.exit_code == 0, r.output
    last_a = sorted((whole / "snapshots").glob("*.h5"))[-1]
    last_b = sorted((part / "snapshots").glob("*.h5"))[-1]
    assert last_a.name == last_b.name
    with h5py.File(last_a) as fa, h5py.File(last_b) as fb:
        for name in fa["particles"]:
            assert np.array_equal(fa["particles"][name][()], fb["particles"][name][()]), name


def test_max_wall_time_counts_from_the_process_start_and_keeps_a_margin_for_the_checkpoint(tmp_path, monkeypatch):
    """The limit is on the process's age (set-up and compilation count), and the run stops while a checkpoint
    write (at first 1 s plus its size at 50 MB/s) and the last step still fit under it."""
    import csph.engine.run as run_module
    from typer.testing import CliRunner

    from csph.cli import app

    case = _slot_case_file(tmp_path, 0.002)
    runner = CliRunner()
    # a process 1000 s old (a long set-up, say): a limit of 999 s is past at the first step
    monkeypatch.setattr(run_module, "process_age", lambda: 1000.0)
    r = runner.invoke(app, ["run", str(case), "-o", str(tmp_path / "old"), "--no-progress", "--max-wall-time", "999"])
    assert r.exit_code == 0, r.output
    assert "stopped by the wall-time limit (--max-wall-time 999 s from the process start, 1000.0 s elapsed" in r.output
    assert "at step 1," in r.output
    # 100 s old against a limit of 100.5 s: not yet past it, but the checkpoint's write would not fit
    monkeypatch.setattr(run_module, "process_age", lambda: 100.0)
    r = runner.invoke(app, ["run", str(case), "-o", str(tmp_path / "margin"), "--no-progress",
                            "--max-wall-time", "100.5"])
    assert r.exit_code == 0 and "at step 1," in r.output and "kept for the checkpoint and the last step" in r.output
    # with room to spare the run finishes
    r = runner.invoke(app, ["run", str(case), "-o", str(tmp_path / "room"), "--no-progress", "--max-wall-time", "1e6"])
    assert r.exit_code == 0 and "finished:" in r.output


def test_process_age_counts_from_the_start_of_the_process():
    import subprocess
    import sys

    code = "import time; time.sleep(0.5); from csph.engine.run import process_age; print(process_age())"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert 0.5 <= float(done.stdout) < 60.0


def test_sigterm_finishes_the_step_writes_a_checkpoint_and_exits_zero(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    case = _slot_case_file(tmp_path, 1.0)  # far longer than the test waits
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "csph", "run", str(case), "-o", str(out), "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 120
        while not (out / "snapshots" / "snapshot_000001.h5").exists():
            assert proc.poll() is None and time.time() < deadline, proc.communicate()
            time.sleep(0.1)
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 0, stderr
    assert "stopped by SIGTERM" in stdout and "csph restart" in stdout
    checkpoints = list((out / "checkpoints").glob("checkpoint_*.h5"))
    assert len(checkpoints) == 1 and read_checkpoint(checkpoints[0])["time"] < 1.0


def test_a_kill_during_a_checkpoint_write_leaves_the_earlier_ones_intact(tmp_path):
    """SIGKILL a process that does nothing but write checkpoints, over and over (so the kill lands inside a
    write, between opening the temporary file and renaming it): every checkpoint under its final name reads
    back with valid checksums; at most a .tmp file is left half written."""
    import signal
    import subprocess
    import sys
    import textwrap
    import time

    script = tmp_path / "writer.py"
    script.write_text(textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(Path(__file__).resolve().parents[1])!r})
        from pathlib import Path
        from csph.engine.simulation import Simulation
        from csph.io.checkpoint import write_checkpoint
        from tests.helpers import loaded, slot_case
        sim = Simulation(loaded(slot_case()).case)
        out = Path({str(tmp_path)!r})
        write_checkpoint(out / "first.h5", sim, "name: x\\n")
        k = 0
        while True:
            write_checkpoint(out / f"later_{{k % 3}}.h5", sim, "name: x\\n")
            k += 1
    """))
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.time() + 120
        while not (tmp_path / "later_2.h5").exists():
            assert proc.poll() is None and time.time() < deadline, proc.communicate()
            time.sleep(0.02)
        time.sleep(0.137)  # somewhere inside a later write
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        proc.kill()
    finished = sorted(tmp_path.glob("*.h5"))
    assert (tmp_path / "first.h5") in finished and len(finished) >= 3
    for path in finished:
        read_checkpoint(path)  # raises on a damaged file
    assert all(p.name.endswith(".h5.tmp") for p in tmp_path.glob("*.tmp"))


def test_a_restart_may_seed_an_inlet_but_not_change_it():
    from csph.engine.run import _allowed_on_restart

    for path in ("time.end", "guard.density_error", "inlets.0.perturbation", "inlets.12.perturbation.amplitude"):
        assert _allowed_on_restart(path), path
    for path in ("inlets.0.velocity", "inlets.x.perturbation", "inlets", "particles.spacing", "walls.0.motion"):
        assert not _allowed_on_restart(path), path


def test_the_mpio_driver_is_chosen_only_with_a_parallel_h5py_and_ranks(monkeypatch):
    from types import SimpleNamespace

    from csph.io.checkpoint import mpio_available
    from csph.parallel.serial import SerialCommunicator

    ranks = SimpleNamespace(whole_state=False)
    assert not mpio_available(SerialCommunicator())
    monkeypatch.setattr(h5py, "get_config", lambda: SimpleNamespace(mpi=False))
    assert not mpio_available(ranks)  # the pip wheels: rank 0 writes
    monkeypatch.setattr(h5py, "get_config", lambda: SimpleNamespace(mpi=True))
    assert mpio_available(ranks)
    monkeypatch.setenv("CSPH_NO_MPIO", "1")
    assert not mpio_available(ranks)


def test_a_simulation_gives_and_takes_its_own_state():
    """The simulation, its integrator and its inlets give their state as a dict of scalars and arrays and
    take it back; the extrapolated midpoint's dict carries the age of its rates, which tells the
    predictor-corrector to evaluate them afresh, and without it the extrapolated midpoint starts without
    history."""
    def sim_of(integrator):
        data = slot_case()
        data["time"]["integrator"] = integrator
        return Simulation(loaded(data).case)

    extrapolated, corrector = sim_of("extrapolated_midpoint"), sim_of("predictor_corrector")
    for _ in range(5):
        extrapolated.step()
        corrector.step()
    state = extrapolated.state_dict()
    assert (state["step"], state["time"], state["dt"]) == (5, extrapolated.time, extrapolated.dt)
    assert set(state["integrator"]) == {"umax", "amax", "density_error", "finite", "rate_age", "history_age",
                                        "previous_amax"}
    assert state["inflow"]["states"] and state["neighbour_reference"] is not None
    fresh = sim_of("extrapolated_midpoint")
    assert fresh.load_state(state) is False
    assert fresh.state_dict()["integrator"] == state["integrator"] and fresh.step_count == 5
    assert fresh.state_dict()["inflow"] == state["inflow"]
    assert sim_of("predictor_corrector").load_state(state) is True  # a midpoint's rates: evaluate afresh
    assert fresh.load_state(corrector.state_dict()) is False
    assert fresh.integrator.history_age is None and fresh.integrator.previous_amax == corrector.integrator.amax
    rows = corrector.state.owned_rows()
    assert list(rows) == corrector.state.row_names() and len(rows["id"]) == corrector.state.n_owned
