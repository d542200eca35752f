"""MPI: the same answer on 1, 2 and 3 ranks, restarts across rank counts, and bad launches.

Each test starts `mpiexec -n N python -m csph ...` as a subprocess with a timeout, so that a failing
rank cannot hang the suite (our own launcher; the tests themselves run in the ordinary pytest process).
One numba thread per rank, as on a cluster node shared among ranks.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from csph.case.loader import load_case
from csph.io.snapshots import read_snapshot
from tests.coarse_cases import CASES as SHIPPED
from tests.helpers import slot_case

pytestmark = pytest.mark.mpi

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"
MPIEXEC = shutil.which("mpiexec", path=str(Path(sys.executable).parent)) or shutil.which("mpiexec")
if MPIEXEC is None:
    pytest.skip("no mpiexec (install the mpi extra: pip install -e '.[mpi,test]')", allow_module_level=True)
pytest.importorskip("mpi4py")

TOLERANCE = 1e-10  # relative, per field, against the field's largest magnitude


def csph(ranks: int, *args, timeout: float = 300, env=None) -> subprocess.CompletedProcess:
    environment = dict(os.environ, NUMBA_NUM_THREADS="1", **(env or {}))
    command = [MPIEXEC, "-n", str(ranks), sys.executable, "-m", "csph", *map(str, args)]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=environment, cwd=ROOT)


def last_snapshot(run: Path) -> dict:
    return read_snapshot(sorted((run / "snapshots").glob("snapshot_*.h5"))[-1])


def assert_same_particles(a: dict, b: dict, tolerance: float = TOLERANCE) -> None:
    assert a["step"] == b["step"] and a["time"] == b["time"]
    oa, ob = np.argsort(a["id"]), np.argsort(b["id"])
    assert np.array_equal(a["id"][oa], b["id"][ob])
    assert np.array_equal(a["kind"][oa], b["kind"][ob])
    for name in ("position", "velocity", "density", "pressure", "polymer_stress"):
        if name not in a:
            continue
        x, y = a[name][oa], b[name][ob]
        scale = np.abs(x).max() or 1.0
        assert np.abs(x - y).max() <= tolerance * scale, (name, np.abs(x - y).max() / scale)


def slot_file(folder: Path) -> Path:
    data = slot_case()
    data["fluid_blocks"] = [{"min": [0.0, 0.0], "max": [0.04, 0.01]}]
    data["time"] = {"end": 0.05}
    path = folder / "slot.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def assert_one_reduction_per_step(log: str, out: Path, inflow: bool) -> None:
    """The time step, the guard's verdicts, stop requests and the neighbour-list rebuild plan travel in one
    reduction per step; beyond it only set-up (a few), each diagnostics row (the particles outside the
    region) and, with inlets, each layer release (its mass and the reservoir's rear) reduce."""
    import re

    found = re.search(r"MPI rank 0: (\d+) reductions in (\d+) steps", log)
    assert found, log
    reductions, steps = int(found.group(1)), int(found.group(2))
    rows = len((out / "diagnostics.csv").read_text().splitlines()) - 1
    extra = reductions - steps - rows
    if inflow:
        assert extra <= 0.2 * steps, (reductions, steps, rows)  # releases every 5 to 10 steps here
    else:
        assert extra <= 10, (reductions, steps, rows)  # measured: 8 (set-up)


CONTRACT = {
    # Newtonian TSPH, periodic on both axes (no walls): the vortex crosses every rank boundary
    "taylor_green_periodic": (CASES / "taylor_green.yaml", ["particles.spacing=0.04"]),
    # XPP with the corrected gradient (CSPH) between walls, periodic along the channel; shifted, with the
    # shifted particles' velocity, density and stress Taylor-corrected from their neighbours' (halo) values
    "xpp_csph_walls": (CASES / "poiseuille_xpp.yaml", ["particles.spacing=5e-5", "domain.max=[1.2e-3, 1.0e-3]",
                                                       "fluid_blocks.0.max=[1.2e-3, 1.0e-3]",
                                                       "scheme.particle_shifting.form=fickian",
                                                       "scheme.particle_shifting.correct_fields=true"]),
    # an inlet: releases and top-ups of reserves spread over the ranks
    "slot_inlet": (None, []),
    # the same with the split viscosity, whose momentum pass reads the neighbours' velocity gradient
    "slot_inlet_split": (None, ["scheme.viscous_form=split"]),
    # the extrapolated midpoint: its rate history migrates with the particles and starts at zero for new ones
    "slot_inlet_extrapolated": (None, ["time.integrator=extrapolated_midpoint"]),
    # a moving wall: the sliding plate spans the ranks, its halo copies move with it
    "moving_plate": (CASES / "couette_moving_wall.yaml", ["particles.spacing=5e-5", "domain.max=[2e-3, 1.2e-3]",
                                                          "walls.1.max=[2e-3, 1.2e-3]",
                                                          "fluid_blocks.0.max=[2e-3, 1.0e-3]"]),
    # mirror walls: each wall particle's fit reads the fluid around its mirror point, in the widened halo, with
    # the polymer stress and the stress form's ghost velocities (the walls' velocity gradient)
    "xpp_csph_mirror_walls": (CASES / "poiseuille_xpp.yaml", ["particles.spacing=5e-5", "domain.max=[1.2e-3, 1.0e-3]",
                                                              "fluid_blocks.0.max=[1.2e-3, 1.0e-3]",
                                                              "scheme.viscous_form=stress",
                                                              "wall_particles.treatment=mirror"]),
}


# implicit viscosity (time.viscosity: implicit): the solver's inner products are reductions, so each rank count
# sums them in its own order; the particles agree to the solver's tolerance, set tight here
IMPLICIT = ["time.viscosity=implicit", "time.viscous_tolerance=1e-10"]
CONTRACT.update({
    # conjugate gradients: no walls
    "taylor_green_implicit": (CASES / "taylor_green.yaml", ["particles.spacing=0.04", *IMPLICIT]),
    # BiCGSTAB over walls' ghost velocities, reserves and released fluid
    "slot_inlet_implicit": (None, IMPLICIT),
    # the stress form's operator (two passes, its stress in the halo) with XPP, CSPH and the extrapolated midpoint
    "xpp_csph_walls_implicit": (CASES / "poiseuille_xpp.yaml", ["particles.spacing=5e-5", "domain.max=[1.2e-3, 1.0e-3]",
                                                                "fluid_blocks.0.max=[1.2e-3, 1.0e-3]",
                                                                "scheme.viscous_form=stress",
                                                                "time.integrator=extrapolated_midpoint", *IMPLICIT]),
})
IMPLICIT_TOLERANCE = 1e-8
# the mirror walls' fits sum the fluid around each mirror point in each rank's row order, and this channel's
# pressure (3e-6 Pa from densities of 1000 kg/m^3) keeps the densities' round-off: 1.5e-10 of it on 3 ranks
MIRROR_TOLERANCE = 1e-9

CONTRACT_STEPS = {"slot_inlet": 200, "slot_inlet_split": 200, "slot_inlet_extrapolated": 200,
                  "slot_inlet_implicit": 200}  # else 60
SHIPPED_STEPS = 64  # every coarse inlet case has released fluid by then (the STL mould's slow nozzle after 48)


@pytest.fixture(scope="module")
def contract_runs(tmp_path_factory):
    """The CONTRACT cases, and every shipped case at its coarse resolution for SHIPPED_STEPS steps, on 1, 2 and
    3 ranks: one launch per rank count runs them all (tests/coarse_cases.py), so that imports and compilation
    are paid for once. {ranks: (folder, completed process)}; each case's run is folder/NAME."""
    import json

    from tests.coarse_cases import shipped_specs

    out = tmp_path_factory.mktemp("contract")
    slot = slot_file(out)
    specs = [{"name": name, "case": str(case or slot),
              "overrides": sets + [f"time.max_steps={CONTRACT_STEPS.get(name, 60)}"]}
             for name, (case, sets) in CONTRACT.items()]
    specs += [dict(spec, name=f"shipped_{spec['name']}") for spec in shipped_specs(SHIPPED_STEPS)]
    (out / "specs.json").write_text(json.dumps(specs))
    runs = {}
    for ranks in (1, 2, 3):
        folder = out / f"ranks{ranks}"
        folder.mkdir()
        command = [MPIEXEC, "-n", str(ranks), sys.executable, "-m", "tests.coarse_cases", str(folder),
                   str(out / "specs.json")]
        done = subprocess.run(command, capture_output=True, text=True, timeout=1200, cwd=ROOT,
                              env=dict(os.environ, NUMBA_NUM_THREADS="1"))
        runs[ranks] = (folder, done)
    return runs


def launched(runs, ranks: int) -> Path:
    folder, done = runs[ranks]
    assert done.returncode == 0, (ranks, done.stderr[-3000:])
    return folder


@pytest.mark.parametrize("name", list(CONTRACT))
def test_one_two_and_three_ranks_give_the_same_particles(contract_runs, name):
    inflow = name.startswith("slot_inlet")
    steps = CONTRACT_STEPS.get(name, 60)  # the slot releases its first layers after about 60 steps
    runs = {}
    for ranks in (1, 2, 3):
        out = launched(contract_runs, ranks) / name
        runs[ranks] = last_snapshot(out)
        if ranks > 1:
            log = (out / "run.log").read_text()
            assert f"{ranks} MPI ranks" in log
            if not name.endswith("implicit"):  # the solver reduces its inner products
                assert_one_reduction_per_step(log, out, inflow=inflow)
    assert runs[1]["step"] == steps
    if inflow:
        assert np.count_nonzero(runs[1]["kind"] == 0) > np.count_nonzero(runs[1]["kind"] == 2)  # fluid released
    for ranks in (2, 3):
        tolerance = (IMPLICIT_TOLERANCE if name.endswith("implicit") else MIRROR_TOLERANCE if "mirror" in name
                     else TOLERANCE)
        assert_same_particles(runs[1], runs[ranks], tolerance)


@pytest.mark.parametrize("name", [p.stem for p in SHIPPED])
def test_every_shipped_case_gives_the_serial_particles_on_two_and_three_ranks(contract_runs, name):
    """Each case of cases/ on 2 ranks, and on 3 where it has at least 100 particles a rank, against its serial
    run by particle id after SHIPPED_STEPS steps (inlet cases release fluid in that time)."""
    serial = last_snapshot(launched(contract_runs, 1) / f"shipped_{name}")
    assert serial["step"] == SHIPPED_STEPS
    if load_case(ROOT / "cases" / f"{name}.yaml").case.inlets:
        assert np.count_nonzero(serial["kind"] == 0) > 0, "no fluid released: run more steps"
    two = launched(contract_runs, 2)
    assert (two / f"shipped_{name}").is_dir(), (two / f"shipped_{name}.refused").read_text()
    assert_same_particles(serial, last_snapshot(two / f"shipped_{name}"))
    three = launched(contract_runs, 3)
    if not (three / f"shipped_{name}").is_dir():
        assert "fewer than 100 per rank" in (three / f"shipped_{name}.refused").read_text()
        assert len(serial["id"]) < 300
    else:
        assert_same_particles(serial, last_snapshot(three / f"shipped_{name}"))


def test_a_checkpoint_of_two_ranks_restarts_on_three_then_on_one(tmp_path):
    """2 ranks to step 40, 3 ranks to step 80, 1 rank to step 120, against one serial run of 120 steps."""
    case = slot_file(tmp_path)
    straight, pieces = tmp_path / "straight", tmp_path / "pieces"
    done = csph(1, "run", case, "-o", straight, "--no-progress", "--set", "time.max_steps=120")
    assert done.returncode == 0, done.stderr
    done = csph(2, "run", case, "-o", pieces, "--no-progress", "--set", "time.max_steps=40")
    assert done.returncode == 0, done.stderr
    import h5py

    from csph.io.checkpoint import WRITER_MPIO, WRITER_RANK0, read_checkpoint

    # with a parallel h5py (a site or Debian build) the ranks write together; with the pip wheels, rank 0
    written = sorted((pieces / "checkpoints").glob("checkpoint_*.h5"))[-1]
    assert read_checkpoint(written, load=False)["writer"] == (WRITER_MPIO if h5py.get_config().mpi else WRITER_RANK0)
    done = csph(3, "restart", pieces, "--no-progress", "--set", "time.max_steps=80")
    assert done.returncode == 0, done.stderr
    assert "written on 2 rank(s) and continues on 3" in (pieces / "run.log").read_text()
    done = csph(1, "restart", pieces, "--no-progress", "--set", "time.max_steps=120")
    assert done.returncode == 0, done.stderr
    assert_same_particles(last_snapshot(straight), last_snapshot(pieces))
    # the files of a parallel run are the serial ones: info and export read them
    from typer.testing import CliRunner

    from csph.cli import app

    info = CliRunner().invoke(app, ["info", str(pieces)])
    assert info.exit_code == 0 and "checksums valid" in info.output
    export = CliRunner().invoke(app, ["export-vtk", str(pieces), "-o", str(tmp_path / "vtk")])
    assert export.exit_code == 0, export.output


def test_too_many_ranks_for_the_case_is_refused_by_every_rank(tmp_path):
    from tests.coarse_cases import COARSE

    sets = [a for o in COARSE["couette_moving_wall"] for a in ("--set", o)]  # 204 particles
    done = csph(3, "run", CASES / "couette_moving_wall.yaml", *sets, "-o", tmp_path / "run", "--no-progress",
                timeout=120)
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("fewer than 100 per rank") == 1  # rank 0 alone says it
    assert not (tmp_path / "run").exists()


def test_ranks_reading_different_cases_are_refused(tmp_path):
    case = slot_file(tmp_path)
    command = [MPIEXEC, "-n", "1", sys.executable, "-m", "csph", "run", str(case), "-o", str(tmp_path / "run"),
               "--no-progress", ":", "-n", "1", sys.executable, "-m", "csph", "run", str(case), "-o",
               str(tmp_path / "run"), "--no-progress", "--set", "time.end=0.5"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=120,
                          env=dict(os.environ, NUMBA_NUM_THREADS="1"), cwd=ROOT)
    assert done.returncode != 0
    assert "the ranks read different cases (ranks [1] differ from rank 0)" in done.stderr


RANK_FAULT = """
import sys
from csph.cli import app
from csph.engine.simulation import Simulation
from csph.parallel.launch import launched_ranks

step = Simulation.step


def failing(self, dt_max=None):
    if launched_ranks()[0] == 1 and self.step_count == 5:
        raise RuntimeError("a fault planted on rank 1")
    return step(self, dt_max)


Simulation.step = failing
app(sys.argv[1:], prog_name="csph")
"""


def test_a_fault_on_one_rank_is_recorded_in_the_run_log_and_ends_the_job_with_exit_code_4(tmp_path):
    script = tmp_path / "rank_fault.py"
    script.write_text(RANK_FAULT)
    out = tmp_path / "run"
    command = [MPIEXEC, "-n", "2", sys.executable, str(script), "run", str(slot_file(tmp_path)), "-o", str(out),
               "--no-progress"]
    environment = {k: v for k, v in os.environ.items() if k != "CSPH_DEBUG"}
    done = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=ROOT,
                          env=dict(environment, NUMBA_NUM_THREADS="1"))
    assert done.returncode == 4, done.stderr
    assert "Traceback" not in done.stderr + done.stdout
    assert "internal error on rank 1 at step 5" in done.stderr and "a fault planted on rank 1" in done.stderr
    log = (out / "run.log").read_text()
    assert "ERROR run stopped: csph: internal error on rank 1 at step 5" in log and "| Traceback" in log
    from typer.testing import CliRunner

    from csph.cli import app

    info = CliRunner().invoke(app, ["info", str(out)])
    assert "status: failed: csph: internal error on rank 1" in info.output


def test_mpiexec_without_mpi4py_says_so(tmp_path):
    """A Python where mpi4py cannot be imported, started as 2 ranks (the launcher's variables set by hand)."""
    stub = tmp_path / "stub" / "mpi4py"
    stub.mkdir(parents=True)
    (stub / "__init__.py").write_text("raise ImportError('no mpi4py here')\n")
    env = dict(os.environ, PMI_SIZE="2", PMI_RANK="0", PYTHONPATH=f"{stub.parent}{os.pathsep}{ROOT}")
    done = subprocess.run([sys.executable, "-m", "csph", "run", str(slot_file(tmp_path)), "-o",
                           str(tmp_path / "run"), "--no-progress"], capture_output=True, text=True, timeout=120,
                          env=env, cwd=ROOT)
    assert done.returncode == 2, done.stderr
    assert "one of 2 MPI ranks" in done.stderr and "mpi4py is not installed" in done.stderr
    assert "Traceback" not in done.stderr and not (tmp_path / "run").exists()


def test_sigterm_to_mpiexec_stops_every_rank_at_the_same_step_with_one_checkpoint(tmp_path):
    """MPICH's mpiexec forwards SIGTERM to the ranks; the stop request travels in the step's reduction, so
    all ranks checkpoint and end together (exit 0)."""
    import signal
    import time

    case = slot_file(tmp_path)
    out = tmp_path / "run"
    command = [MPIEXEC, "-n", "2", sys.executable, "-m", "csph", "run", str(case), "-o", str(out), "--no-progress",
               "--set", "time.end=5.0"]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, NUMBA_NUM_THREADS="1"), cwd=ROOT)
    try:
        deadline = time.time() + 240
        while not (out / "snapshots" / "snapshot_000001.h5").exists():
            assert proc.poll() is None and time.time() < deadline, proc.communicate()
            time.sleep(0.2)
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 0, stderr
    assert stdout.count("stopped by SIGTERM") == 1 and "csph restart" in stdout
    from csph.io.checkpoint import read_checkpoint

    checkpoints = sorted((out / "checkpoints").glob("checkpoint_*.h5"))
    assert len(checkpoints) == 1 and read_checkpoint(checkpoints[0])["ranks"] == 2


MISSED_PLAN = '''
import json, sys
import numpy as np
from csph.case.loader import load_case
from csph.engine.integrator import PredictorCorrector
from csph.engine.simulation import Simulation
from csph.parallel.mpi import MpiCommunicator
from csph.parallel.step_plan import MpiStepPlan

plan = MpiStepPlan.plan_step
integrator, miss = sys.argv[2], sys.argv[3]
if miss == "end":
    # ignore the shifts: the final evaluation, after the shift, misses
    MpiStepPlan.plan_step = lambda self, dt, d, u, a, shift, box=None: plan(self, dt, d, u, a, 0.0, box)
else:
    # a fifth of the speed: the midpoint (or, after a rebuild there, the shift) misses
    MpiStepPlan.plan_step = lambda self, dt, d, u, a, shift, box=None: plan(self, dt, d, 0.2 * u, a, 0.0, box)
redone = [0]
measure = PredictorCorrector._measure


def counting(self):
    redone[0] += bool(self.system.step_plan.stale)
    return measure(self)


PredictorCorrector._measure = counting
case = load_case(sys.argv[1], ["particles.spacing=0.04", f"time.integrator={integrator}"]).case
comm = MpiCommunicator()
sim = Simulation(case, comm=comm)
for _ in range(100):
    sim.step()
rows = comm.gather_rows(sim.state, ["id", "position", "velocity"])
total_redone = comm.comm.allreduce(redone[0])
if comm.rank == 0:
    serial = Simulation(case)
    for _ in range(100):
        serial.step()
    s = serial.state
    a, b = np.argsort(rows["id"]), np.argsort(s.id[: s.n_owned])
    errors = {k: float(np.abs(rows[k][a] - getattr(s, k)[: s.n_owned][b]).max() / np.abs(getattr(s, k)).max())
              for k in ("position", "velocity")}
    print(json.dumps({"redone": total_redone, "errors": errors}))
'''


@pytest.mark.parametrize("integrator, miss", [("predictor_corrector", "end"), ("predictor_corrector", "within"),
                                              ("extrapolated_midpoint", "within")])
def test_a_missed_rebuild_plan_is_caught_and_the_evaluation_redone(tmp_path, integrator, miss):
    """With the shifts left out of the rebuild plan, some final evaluations find their list stale; the
    step's reduction has every rank rebuild and evaluate again, and the run still gives the serial answer.
    With the plan's speed too low an evaluation within the step (the extrapolated midpoint's one, the
    predictor-corrector's midpoint) or the shift goes stale, and every rank takes the step again from its
    start."""
    import json

    script = tmp_path / "missed_plan.py"
    script.write_text(MISSED_PLAN)
    environment = dict(os.environ, NUMBA_NUM_THREADS="1")
    done = subprocess.run([MPIEXEC, "-n", "2", sys.executable, str(script), str(CASES / "taylor_green.yaml"),
                           integrator, miss],
                          capture_output=True, text=True, timeout=300, env=environment, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert result["redone"] > 0  # measured: 6 redone evaluations in 100 steps (31 steps redone, extrapolated)
    if integrator == "predictor_corrector":
        # the vortex's shifting amplifies round-off to about 5e-10 in 100 steps, forced or not (measured 3.5e-10
        # forced, 4.8e-10 unforced); a list missing pairs would be off by 1e-3 or more. A redone step starts
        # from rates evaluated afresh at its start, equal to the first ones to round-off.
        assert max(result["errors"].values()) < 1e-8, result
    else:
        # a redone step starts from the state's own rates, not the extrapolated ones: a difference at the
        # truncation error, measured 7.7e-6 after 31 redone steps; a step taken twice without going back to
        # its start is off by 0.1
        assert max(result["errors"].values()) < 1e-4, result


def test_a_list_lasts_while_the_whole_flow_moves_one_way(tmp_path):
    """Under MPI the list is also kept while the box of all displacements has a diagonal within the skin:
    a fluid translating at a uniform velocity rebuilds once per skin of travel, not once per half skin."""
    import re

    out = tmp_path / "translate"
    done = csph(2, "run", CASES / "taylor_green.yaml", "-o", out, "--no-progress", "--set", "particles.spacing=0.04",
                "--set", "fluid_blocks.0.velocity={type: uniform, value: [1.0, 0.5]}",
                "--set", "scheme.particle_shifting.form=none", "--set", "time.max_steps=100")
    assert done.returncode == 0, done.stderr
    builds = int(re.search(r"MPI rank 0: \d+ reductions in \d+ steps, (\d+) neighbour-list builds",
                           (out / "run.log").read_text()).group(1))
    snap = last_snapshot(out)
    travel = math.hypot(1.0, 0.5) * snap["time"]
    skin = 0.2 * 1.5 * 0.04  # 0.2 h
    # measured: 17 builds for 12.4 skins of travel (the plan keeps a margin of the step's reach on each side
    # of the box); 26 with the half-skin test alone
    assert builds <= 2 + travel / (0.6 * skin), (builds, travel / skin)


SHARE_SCRIPT = """
import json, sys
import numpy as np
from mpi4py import MPI
from csph.analysis.fill import FillMeasures
from csph.case.loader import load_case
from csph.engine.simulation import Simulation
from csph.parallel.mpi import MpiCommunicator, particle_weights
import csph.scene.build as build

sample, chunk = int(sys.argv[1]), int(sys.argv[2])  # the cut's fluid sample and the lattice chunk
if sample:
    MpiCommunicator.CUT_SAMPLE = sample
if chunk:
    build.CHUNK_POINTS = chunk
case = load_case(sys.argv[3], sys.argv[4:]).case
comm = MpiCommunicator()
sim = Simulation(case, comm=comm)
fill = FillMeasures(case, sim.scene)
held = len(sim.scene.kind)
n = sim.state.n_owned
rows = {name: getattr(sim.state, name)[:n] for name in ("position", "velocity", "density", "mass", "kind")}
load = float(particle_weights(rows["kind"]).sum())  # the weighted count the cut balances
gathered = MPI.COMM_WORLD.gather((held, n, sim.state.id[:n], rows, fill.sections, load), root=0)
if comm.rank == 0:
    whole = build.build_scene(case)
    serial = FillMeasures(case, whole)
    ids = np.concatenate([g[2] for g in gathered])
    order = np.argsort(ids)
    same = all(np.array_equal(np.concatenate([g[3][name] for g in gathered])[order],
                              getattr(whole, name).astype(getattr(sim.state, name).dtype))
               for name in rows)
    print(json.dumps({"held": [g[0] for g in gathered], "owned": [g[1] for g in gathered],
                      "total": len(whole.kind), "ids_complete": ids[order].tolist() == list(range(len(whole.kind))),
                      "same_rows": same, "sections": [g[4] for g in gathered], "serial_sections": serial.sections,
                      "loads": [g[5] for g in gathered]}))
"""


@pytest.mark.parametrize("case, sets, sample, chunk", [
    # an inlet case with walls and reserves (no fluid at the start): the cut from every particle
    ("jet_2d.yaml", ["particles.spacing=1e-3"], 0, 0),
    # a fluid block (1,653 particles) cut from every 5th, built in chunks of 500 lattice points
    ("dam_break.yaml", ["particles.spacing=0.002"], 300, 500),
])
def test_each_rank_builds_and_holds_only_its_share_of_the_scene(tmp_path, case, sets, sample, chunk):
    """Each rank builds its own share of the scene: no rank holds the whole scene, every particle is
    held once with its global id and the serial scene's values, the shares balance when the cut comes
    from a sample, and every rank's fill measures take the serial run's jet sections."""
    import json

    script = tmp_path / "share.py"
    script.write_text(SHARE_SCRIPT)
    environment = dict(os.environ, NUMBA_NUM_THREADS="1")
    done = subprocess.run([MPIEXEC, "-n", "3", sys.executable, str(script), str(sample), str(chunk),
                           str(CASES / case), *sets],
                          capture_output=True, text=True, timeout=300, env=environment, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert result["held"] == result["owned"], result
    assert sum(result["owned"]) == result["total"] and max(result["owned"]) < result["total"], result
    assert result["ids_complete"] and result["same_rows"], result
    if case == "jet_2d.yaml":
        assert result["serial_sections"] == [4 * 4]  # 4 particles across the slot, 4 layers in its width
    if sample:
        loads = result["loads"]
        assert max(loads) < 1.1 * sum(loads) / 3, result  # balanced to 10 % from the sample
    assert all(f == result["serial_sections"] for f in result["sections"]), result
