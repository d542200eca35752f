"""The blow-up guard: each check trips on the state it is meant for, names the particles, and a run it
stops leaves a crash snapshot, its checkpoints and exit code 3."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from csph.case.loader import load_case
from csph.cli import app
from csph.engine.guard import BlowUp
from csph.engine.simulation import Simulation
from csph.io.checkpoint import read_checkpoint
from csph.io.snapshots import read_snapshot
from tests.helpers import loaded, slot_case

CASES = Path(__file__).resolve().parents[1] / "cases"


def slot_sim(**changes):
    """The slot inlet over a pool 1 cm deep."""
    data = slot_case()
    data["fluid_blocks"] = [{"min": [0.0, 0.0], "max": [0.04, 0.01]}]
    data.update(changes)
    return Simulation(loaded(data).case)


def fluid_row(sim, k=0):
    return int(np.flatnonzero(sim.state.kind[: sim.state.n_owned] == 0)[k])


def test_a_non_finite_density_names_the_particle_and_where_it_was():
    sim = slot_sim()
    for _ in range(3):
        sim.step()
    i = fluid_row(sim, 2)
    sim.state.density[i] = np.nan
    sim.integrator._measure()
    with pytest.raises(BlowUp) as info:
        sim._check()
    e = info.value
    assert e.check == "non-finite" and e.particle_ids == [int(sim.state.id[i])]
    assert f"id {int(sim.state.id[i])} at (" in e.message and "step 3" in e.message
    assert "the step dt = " in e.message and "Mach number" in e.message and e.exit_code == 3


def test_a_particle_outside_the_region_is_named():
    sim = slot_sim()
    sim.step()
    i = fluid_row(sim)
    lost = int(sim.state.id[i])
    sim.state.position[i] = [0.02, -1.0]  # far below the box, whose top is open
    sim.system.evaluate()  # the neighbour search finds it outside (and may reorder the particles)
    with pytest.raises(BlowUp) as info:
        sim._check()
    assert info.value.check == "left-domain" and info.value.particle_ids == [lost]
    assert "(0.02, -1) m" in info.value.message


def test_a_density_error_above_the_threshold_names_the_worst_first():
    sim = slot_sim()
    sim.step()
    rows = [fluid_row(sim, k) for k in (0, 1)]
    sim.state.density[rows[0]] = 1150.0
    sim.state.density[rows[1]] = 1300.0
    sim.integrator._measure()
    with pytest.raises(BlowUp) as info:
        sim._check()
    assert info.value.check == "density-error"
    assert info.value.particle_ids == [int(sim.state.id[rows[1]]), int(sim.state.id[rows[0]])]
    assert "0.3" in info.value.message and "guard.density_error = 0.1" in info.value.message


def test_thresholds_can_be_moved_or_switched_off():
    sim = slot_sim(guard={"density_error": None, "mach": None})
    sim.step()
    sim.state.density[fluid_row(sim)] = 2000.0
    sim.state.velocity[fluid_row(sim)] = [100.0, 0.0]  # five times the sound speed
    sim.integrator._measure()
    sim._check()  # neither check is made
    strict = slot_sim(guard={"mach": 0.02})
    strict.step()
    strict._check()
    fast = fluid_row(strict, 3)
    strict.state.velocity[fast] = [0.0, -0.5]  # 0.025 c0
    strict.integrator._measure()
    with pytest.raises(BlowUp) as info:
        strict._check()
    assert info.value.check == "speed" and "guard.mach = 0.02" in info.value.message
    assert info.value.particle_ids == [int(strict.state.id[fast])]


def test_a_lost_positive_definite_conformation_is_named_with_the_weissenberg_number():
    case = load_case(CASES / "poiseuille_xpp.yaml", ["particles.spacing=1e-4", "domain.max=[1.2e-3, 1.0e-3]",
                                                     "fluid_blocks.0.max=[1.2e-3, 1.0e-3]",
                                                     "scheme.particle_shifting.form=fickian"]).case
    sim = Simulation(case)
    sim.step()
    i = fluid_row(sim, 5)
    g0 = float(sim.options.mode_parameters[0, 0])
    sim.state.polymer_stress[i, 0, 0] = -2.0 * g0  # 1 + tau_xx / G0 < 0
    with pytest.raises(BlowUp) as info:
        sim._check()
    assert info.value.check == "conformation" and info.value.particle_ids == [int(sim.state.id[i])]
    assert "mode 0" in info.value.message and "local Weissenberg number" in info.value.message


def test_a_run_the_guard_stops_exits_3_with_a_crash_snapshot_and_keeps_its_checkpoints(tmp_path):
    """A sound speed far too low for the jet (0.6 m/s against 0.5 m/s entry plus gravity): the falling jet
    outruns it within 20 ms and the run stops with exit code 3, a snapshot of the failed state and the
    checkpoints it had written; a restart that loosens the guard is allowed."""
    data = slot_case()
    data["equation_of_state"] = {"form": "linear", "sound_speed": 0.6}
    data["time"] = {"end": 0.2, "acoustic_factor": 0.5}
    data["output"] = {"every": 0.01, "checkpoint_every": 0.001}
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(data))
    out = tmp_path / "run"
    r = CliRunner().invoke(app, ["run", str(case), "-o", str(out), "--no-progress"])
    assert r.exit_code == 3, r.output
    assert "blow-up guard" in r.output and "Traceback" not in r.output
    crash = sorted(out.glob("crash_step_*.h5"))
    assert len(crash) == 1 and str(crash[0]) in r.output
    failed = read_snapshot(crash[0])
    assert failed["time"] > 0
    fluid = failed["kind"] == 0
    assert "(speed)" in r.output
    assert np.linalg.norm(failed["velocity"][fluid], axis=1).max() > 0.6  # the snapshot holds the failed state
    checkpoints = sorted((out / "checkpoints").glob("checkpoint_*.h5"))
    assert checkpoints and read_checkpoint(checkpoints[-1])["time"] < failed["time"]
    assert str(checkpoints[-1]) in r.output
    assert "blow-up guard" in (out / "run.log").read_text()
    r = CliRunner().invoke(app, ["restart", str(out), "--no-progress", "--set", "guard.mach=2",
                                 "--set", f"time.end={read_checkpoint(checkpoints[-1])['time'] + 0.002}"])
    assert r.exit_code == 0, r.output


def test_an_initial_state_that_fails_is_reported_before_any_output(tmp_path):
    """The hydrostatic pool starts 0.05 % compressed at its floor, above a threshold of 1e-4."""
    data = slot_case()
    data["fluid_blocks"] = [{"min": [0.0, 0.0], "max": [0.04, 0.01], "hydrostatic": True}]
    data["guard"] = {"density_error": 1e-4}
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(data))
    out = tmp_path / "run"
    r = CliRunner().invoke(app, ["run", str(case), "-o", str(out), "--no-progress"])
    assert r.exit_code == 3, r.output
    assert "at step 0, t = 0 s (density-error)" in r.output and "the initial state already fails" in r.output
    assert not out.exists()


def test_a_density_error_above_the_warning_level_is_reported_once_and_the_run_goes_on(tmp_path):
    data = slot_case()
    data["fluid_blocks"] = [{"min": [0.0, 0.0], "max": [0.04, 0.01], "hydrostatic": True}]
    data["guard"] = {"density_warning": 1e-4}  # the hydrostatic floor is 2.5e-4 compressed
    data["time"] = {"end": 0.002}
    data["output"] = {"every": 0.001}
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(data))
    out = tmp_path / "run"
    r = CliRunner().invoke(app, ["run", str(case), "-o", str(out), "--no-progress"])
    assert r.exit_code == 0, r.output
    assert r.output.count("above guard.density_warning = 0.0001") == 1
    assert "above guard.density_warning" in (out / "run.log").read_text()
