"""`csph run`: a Simulation with snapshots, diagnostics, a log and progress."""

from __future__ import annotations

import logging
import os
import sys
import time as _time
import traceback
from pathlib import Path

from csph import __version__
import numpy as np

from csph.engine.guard import BlowUp
from csph.engine.guard import outside_rows as guard_outside
from csph.engine.simulation import Simulation
from csph.analysis.fill import FillMeasures
from csph.errors import CaseError, CsphError, InternalError, OutputError
from csph.parallel.serial import SerialCommunicator
from csph.io.diagnostics import inflow_measures, DiagnosticsWriter, measure
from csph.io.output import check_output_dir, prepare_output_dir
from csph.io.progress import Progress
from csph.io.snapshots import snapshot_name, write_snapshot


def _output_times(end: float, every: float):
    n = int(round(end / every))
    times = [k * every for k in range(1, n + 1) if k * every < end * (1 - 1e-12)]
    times.append(end)
    return times


def _output_schedule(end: float, snapshot_every: float, diagnostics_every: float) -> list[tuple[float, bool]]:
    """(time, write a snapshot) for every output time after t = 0, in order.

    Snapshot and diagnostics times that differ only by rounding (0.1 * 3 and 0.02 * 15)
    are one output time, so diagnostics.csv gets one row per output time, not two.
    """
    events = sorted([(t, True) for t in _output_times(end, snapshot_every)]
                    + [(t, False) for t in _output_times(end, diagnostics_every)])
    tol = 1e-9 * min(snapshot_every, diagnostics_every, end)
    schedule: list[tuple[float, bool]] = []
    for t, snap in events:
        if schedule and t - schedule[-1][0] <= tol:
            schedule[-1] = (max(t, schedule[-1][0]), snap or schedule[-1][1])
        else:
            schedule.append((t, snap))
    return schedule


# what a restart may change: when the run ends, what it writes, the guard's thresholds, the step's
# safety factors and integrator (so that a run the guard stopped can go on from its last checkpoint with a
# smaller step, or a run can change to the integrator its binding limit favours),
# and an inlet's perturbation (it acts only on the layers released from then on, so a jet that stayed
# symmetric can be seeded later). Each entry covers the fields below it; N stands for any list index.
ALLOWED_ON_RESTART = ("time.end", "time.max_steps", "time.step", "time.integrator", "time.acoustic_factor",
                      "time.viscous_factor",
                      "time.force_factor", "output.every", "output.diagnostics_every", "output.checkpoint_every",
                      "output.checkpoint_wall_every", "output.checkpoints_kept", "guard.", "inlets.N.perturbation")


def _allowed_on_restart(path: str) -> bool:
    """Whether a restart may change this dotted path (an entry of ALLOWED_ON_RESTART or a field below one)."""
    parts = path.split(".")
    for entry in ALLOWED_ON_RESTART:
        wanted = entry.rstrip(".").split(".")
        below = entry.endswith(".")  # "guard.": the section's fields, not the section itself
        if len(parts) >= len(wanted) + below and all(
                w == p or (w == "N" and p.isdigit()) for w, p in zip(wanted, parts)):
            return True
    return False


def run_case(loaded, output_dir: Path | None = None, overwrite: bool = False, progress: bool = True,
             warnings: list[str] | None = None, max_wall_time: float | None = None, comm=None) -> Path:
    """Run a loaded case into its output folder; `warnings` from the case checks go into the log.
    `comm`: the MpiCommunicator when this is one of several ranks (rank 0 writes the files)."""
    comm = comm or SerialCommunicator()
    case = loaded.case
    out = Path(output_dir) if output_dir is not None else Path("runs") / case.name
    _check_same_case(comm, loaded)
    # refuse a non-empty folder before the set-up and compilation, but create it only after them,
    # so that a case the engine cannot start leaves no folder behind
    keep = (Path(loaded.source),)  # never empty a folder that holds the case file being run
    on_root(comm, lambda: check_output_dir(out, overwrite, keep=keep))
    wall0 = _time.perf_counter()
    try:
        sim = Simulation(case, comm=comm if comm.parallel else None)
    except CaseError as e:
        raise CaseError(loaded.locate(e.messages)) from None
    _check_rank_count(comm, sim)
    setup_s = _time.perf_counter() - wall0
    _report_setup(comm, sim, setup_s, case.time.end)

    def prepare():
        prepare_output_dir(out, overwrite, ("snapshots", "checkpoints"), keep=keep)
        (out / "case.yaml").write_text(loaded.resolved_yaml())

    on_root(comm, prepare)
    return _run(sim, loaded, out, wall0, setup_s, progress, warnings, resume=None, max_wall_time=max_wall_time)


def _report_setup(comm, sim, setup_s: float, end: float) -> None:
    """Say, before the first step, what the set-up and compilation took: on a first run it is most of
    the wait before the progress starts."""
    count = sim.particle_count  # a reduction under MPI: every rank takes part
    if comm.rank == 0:
        print(f"set-up and compilation took {setup_s:.1f} s; stepping {count:,} particles to t = {end:g} s",
              flush=True)


# fewer particles than this per rank leaves the ranks waiting on each other more than computing
MIN_PARTICLES_PER_RANK = 100


def on_root(comm, action):
    """Run `action` on rank 0 only; what it raises (a CsphError, an OSError) is raised on every rank alike,
    so that no rank goes on waiting for one that has stopped."""
    if not comm.parallel:
        return action()
    failure = None
    result = None
    if comm.rank == 0:
        try:
            result = action()
        except CsphError as e:
            failure = ("csph", e.message, e.exit_code)
        except OSError as e:
            failure = ("os", e.errno, e.strerror, e.filename)
    failure = comm.bcast(failure)
    if failure is not None:
        if failure[0] == "os":
            raise OSError(failure[1], failure[2], failure[3])
        error = OutputError(failure[1])
        error.exit_code, error.collective = failure[2], True
        raise error
    return comm.bcast(result)


def _check_same_case(comm, loaded) -> None:
    if not comm.parallel:
        return
    import hashlib

    digest = hashlib.sha256(loaded.resolved_yaml().encode()).hexdigest()
    digests = comm.comm.allgather(digest)
    differing = [r for r, d in enumerate(digests) if d != digests[0]]
    if differing:
        raise CaseError([f"{loaded.name}: the ranks read different cases (ranks {differing} differ from rank 0); "
                         f"every rank must read the same case file with the same --set options: check that the "
                         f"file is on a file system every node sees, the same on all of them"])


def _check_rank_count(comm, sim) -> None:
    if not comm.parallel:
        return
    total = sim.particle_count
    if total < MIN_PARTICLES_PER_RANK * comm.size:
        raise CaseError([f"mpiexec -n {comm.size}: the case has {total} particles, fewer than "
                         f"{MIN_PARTICLES_PER_RANK} per rank, so most of the ranks' time would go into waiting "
                         f"for each other; use at most {max(1, total // MIN_PARTICLES_PER_RANK)} ranks"])


def latest_checkpoint(run_or_checkpoint: Path) -> Path:
    """The checkpoint a restart continues from: the file given, or the latest in RUN/checkpoints.
    Either way it must sit in the checkpoints folder of a run folder, which the restart writes into."""
    path = Path(run_or_checkpoint)
    if path.is_file():
        run = path.parent.parent
        if path.parent.name != "checkpoints" or not (run / "case.yaml").is_file():
            raise OutputError(f"restart: {path} is not in the checkpoints folder of a run folder (no "
                              f"{run / 'case.yaml'}); the restart writes into the run folder the checkpoint "
                              f"belongs to, so give RUN/checkpoints/checkpoint_*.h5 or the run folder")
        return path
    if not path.exists():
        raise OutputError(f"restart: {path} does not exist; give a run folder or a checkpoint file")
    found = sorted((path / "checkpoints").glob("checkpoint_*.h5")) if path.is_dir() else []
    unfinished = sorted((path / "checkpoints").glob("checkpoint_*.h5.tmp")) if path.is_dir() else []
    if not found and unfinished and (path / "case.yaml").is_file():
        raise OutputError(f"restart: {path} has no checkpoint to continue from: {unfinished[-1].name} is an "
                          f"unfinished checkpoint write (a process killed while writing; safe to delete); start the "
                          f"run again with csph run {path / 'case.yaml'} -o {path} --overwrite (that case.yaml is "
                          f"the case as it ran, overrides applied)")
    if not found or not (path / "case.yaml").is_file():
        raise OutputError(f"restart: {path} is not a run folder with checkpoints (no case.yaml or no "
                          f"checkpoints/checkpoint_*.h5); give a run folder that `csph run` wrote with "
                          f"checkpoints, or a checkpoint file")
    return found[-1]


def _read_restart_checkpoint(checkpoint: Path, load: bool = True) -> dict:
    """Read (`load`) or only verify a checkpoint to restart from. One that does not verify is refused with
    the newest checkpoint of the same run that does."""
    from csph.io.checkpoint import CheckpointError, newest_verified, read_checkpoint

    try:
        return read_checkpoint(checkpoint, load=load)
    except CheckpointError as e:
        if not e.damaged:
            raise CsphError(f"restart: {e.message}") from None
        valid = newest_verified(checkpoint.parent, skip=checkpoint)
        hint = (f"The newest checkpoint of this run that verifies is {valid}; continue from it with: "
                f"csph restart {valid}" if valid else
                f"No other checkpoint in {checkpoint.parent} verifies; start the run again with: "
                f"csph run {checkpoint.parent.parent / 'case.yaml'} --output <a new folder>")
        raise CsphError(f"restart: {e.message}. The file was damaged or changed after csph wrote it, so the "
                        f"run cannot continue from it. {hint}") from None


def restart_run(run_or_checkpoint: Path, overrides=(), progress: bool = True,
                max_wall_time: float | None = None, comm=None) -> Path:
    """Continue a run from a checkpoint in its run folder; only ALLOWED_ON_RESTART may change (`overrides`)."""
    from csph.case.loader import load_case_text
    from csph.engine.restore import restore_simulation

    comm = comm or SerialCommunicator()
    checkpoint = latest_checkpoint(run_or_checkpoint)
    out = checkpoint.parent.parent
    if comm.parallel:
        # rank 0 verifies the checksums block by block; every rank then reads the attributes here and
        # its own rows in restore_simulation, so no rank holds the whole checkpoint
        on_root(comm, lambda: _read_restart_checkpoint(checkpoint, load=False) and None)
        from csph.io.checkpoint import read_checkpoint

        data = read_checkpoint(checkpoint, load=False, verify=False)
    else:
        data = _read_restart_checkpoint(checkpoint)
    original = load_case_text(data["case_yaml"], out / "case.yaml", ()).case
    loaded = load_case_text(data["case_yaml"], out / "case.yaml", tuple(overrides))
    differences = _case_differences(original.model_dump(mode="json"), loaded.case.model_dump(mode="json"))
    refused = [d for d in differences if not _allowed_on_restart(d[0])]
    if refused:
        raise CaseError([f"--set {path}: a restart may change only {', '.join(ALLOWED_ON_RESTART)}; this changes "
                         f"{path} from {old!r} to {new!r}. Start a new run for another case." for path, old, new in refused])
    if loaded.case.time.end <= float(data["time"]):
        raise CaseError([f"time.end: the checkpoint is at t = {float(data['time']):.6g} s, at or past the end time "
                         f"{loaded.case.time.end:.6g} s; give a later end with --set time.end=..."])
    _check_same_case(comm, loaded)
    wall0 = _time.perf_counter()
    sim = restore_simulation(data, loaded.case, comm=comm if comm.parallel else None)
    _check_rank_count(comm, sim)
    setup_s = _time.perf_counter() - wall0
    _report_setup(comm, sim, setup_s, loaded.case.time.end)

    def write_case():
        try:
            (out / "case.yaml").write_text(loaded.resolved_yaml())
        except OSError as e:
            raise OutputError(f"restart: cannot write into the run folder {out} ({e.strerror}); it must be "
                              f"writable (and have free space) for the continued run") from None

    on_root(comm, write_case)
    notes = []
    if data.get("csph_version") != __version__:
        notes.append(f"the checkpoint was written by csph {data.get('csph_version')}, this is csph {__version__}: "
                     f"the continued run need not match, bit for bit, one run without a stop")
        if comm.rank == 0:
            print(f"warning: {notes[-1]}", file=sys.stderr)
    written_on = int(data.get("ranks", 1))
    if written_on != comm.size:
        notes.append(f"the checkpoint was written on {written_on} rank(s) and continues on {comm.size}: the same "
                     f"physics, not the same bits as a run without a stop")
    resume = {"checkpoint": checkpoint, "snapshot_index": int(data["snapshot_index"]),
              "wall_seconds": float(data["wall_seconds"]), "step": int(data["step"])}
    return _run(sim, loaded, out, wall0 - float(data["wall_seconds"]), setup_s, progress, notes, resume=resume,
                max_wall_time=max_wall_time)


def _case_differences(a, b, prefix=""):
    """(dotted path, value in a, value in b) where two case dumps differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            out += _case_differences(a.get(k), b.get(k), f"{prefix}.{k}" if prefix else str(k))
        return out
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        out = []
        for k, (x, y) in enumerate(zip(a, b)):
            out += _case_differences(x, y, f"{prefix}.{k}")
        return out
    return [] if a == b else [(prefix, a, b)]


def _truncate_after(out: Path, step: int, snapshot_index: int) -> None:
    """Drop what an interrupted run wrote after its checkpoint: diagnostics rows of later steps and
    snapshots from `snapshot_index` on."""
    diag = out / "diagnostics.csv"
    if diag.is_file():
        lines = diag.read_text().splitlines(keepends=True)
        kept = lines[:1] + [line for line in lines[1:] if int(line.split(",", 1)[0]) <= step]
        diag.write_text("".join(kept))
    for path in sorted((out / "snapshots").glob("snapshot_*.h5")):
        if int(path.stem.split("_")[1]) >= snapshot_index:
            path.unlink()


def _threads() -> int:
    import numba

    return numba.get_num_threads()


class _OutputView:
    """The owned particles of every rank, gathered on rank 0, with the attributes the diagnostics and
    snapshot writers read from a state."""

    def __init__(self, rows: dict, dim: int):
        for name, array in rows.items():
            setattr(self, name, array)
        self.dim = dim
        self.n_owned = len(rows["id"])
        self.polymer_stress = rows.get("polymer_stress")
        if "corrected" not in rows:
            self.corrected = np.zeros(0, dtype=np.bool_)


def _output_view(sim):
    """The state for diagnostics and snapshots: the state itself, or under MPI the gathered one (on
    rank 0; None on the others)."""
    comm = sim.system.comm
    s = sim.state
    if not comm.parallel:
        return s
    names = ["id", "kind", "position", "velocity", "density", "pressure", "mass"]
    names += [n for n in ("polymer_stress", "corrected", "inlet") if n in s.row_names()]
    rows = comm.gather_rows(s, names)
    return _OutputView(rows, s.dim) if rows is not None else None


class _QuietFileHandler(logging.FileHandler):
    """A log file that never prints a traceback when it cannot be written (a full disk): the snapshot or
    checkpoint write that follows fails too, and that failure is reported as a message."""

    def handleError(self, record):  # noqa: N802 - logging's name
        pass


def process_age() -> float:
    """Seconds since this process started: from /proc on Linux (the interpreter's start, imports and
    compilation included), elsewhere since csph was imported."""
    try:
        with open("/proc/self/stat") as f:
            # the fields after the command name (which may hold spaces) in brackets; starttime is field 22
            started_ticks = float(f.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/uptime") as f:
            uptime = float(f.read().split()[0])
        return max(0.0, uptime - started_ticks / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError):
        return _time.perf_counter() - IMPORTED


IMPORTED = _time.perf_counter()
# the rate a checkpoint is taken to be written at until one has been timed: a busy parallel file system's
CHECKPOINT_WRITE_RATE = 50e6  # B/s


def _checkpoint_bytes_per_row(state) -> float:
    """The bytes a checkpoint holds per particle: every per-particle array of the state."""
    return sum(a.nbytes / a.shape[0] for a in vars(state).values()
               if isinstance(a, np.ndarray) and a.ndim >= 1 and a.shape[0] == state.n and state.n)


class WallTimeLimit:
    """--max-wall-time: the run stops with a checkpoint once the process's age (set-up and compilation
    included) plus a margin reaches the limit. The margin is the checkpoint's write, 1.5 times the last one
    timed (at first 1 s plus its size at CHECKPOINT_WRITE_RATE), and the steps before the stop takes
    effect: the current one, and under MPI the next (the request travels in that step's reduction)."""

    def __init__(self, limit: float, checkpoint_bytes: float, parallel: bool):
        self.limit = limit
        self.write_seconds = 1.0 + checkpoint_bytes / CHECKPOINT_WRITE_RATE
        self.steps_to_stop = 2 if parallel else 1
        self.step_seconds = 0.0
        self._last_step = _time.perf_counter()

    def checkpoint_took(self, seconds: float) -> None:
        self.write_seconds = 1.5 * seconds
        self._last_step = _time.perf_counter()  # the write is not a step

    def step_done(self) -> None:
        now = _time.perf_counter()
        self.step_seconds, self._last_step = now - self._last_step, now

    def margin(self) -> float:
        return self.write_seconds + self.steps_to_stop * self.step_seconds

    def due(self) -> bool:
        return process_age() + self.margin() >= self.limit

    def reason(self) -> str:
        return (f"the wall-time limit (--max-wall-time {self.limit:g} s from the process start, {process_age():.1f} s "
                f"elapsed, {self.margin():.1f} s kept for the checkpoint and the last step)")


def _internal_error(error: Exception, sim, out: Path, rank: int | None) -> InternalError:
    """The one-paragraph report of a fault in csph during a run: where it stopped, on which rank, and what is
    kept (run.log gets the traceback)."""
    where = f" on rank {rank}" if rank is not None else ""
    checkpoints = sorted((out / "checkpoints").glob("checkpoint_*.h5"))
    kept = (f"The checkpoints written before are kept (the latest: {checkpoints[-1].name})" if checkpoints
            else "No checkpoint had been written")
    return InternalError(
        f"csph: internal error{where} at step {sim.step_count}, t = {sim.time:.6g} s: {type(error).__name__}: "
        f"{error}. This is a fault in csph, not in the case: please report it with the case file and "
        f"{out / 'run.log'}, which holds the traceback. {kept}. csph --debug ... (or CSPH_DEBUG=1) prints the "
        f"traceback here too.")


def _remove_partial_writes(out: Path) -> None:
    for folder in (out / "snapshots", out / "checkpoints", out):
        for tmp in folder.glob("*.h5.tmp"):
            tmp.unlink(missing_ok=True)


class _StopRequested(Exception):
    """Raised between steps to end a run early with a checkpoint (a signal or the wall-time limit)."""


def _run(sim, loaded, out: Path, wall0: float, setup_s: float, progress: bool, warnings, resume,
         max_wall_time: float | None = None) -> Path:
    """The run loop. SIGTERM and SIGINT finish the current step, write a checkpoint and end the run
    (exit 0, with how to resume); SIGUSR1 writes a checkpoint and goes on; `max_wall_time` [s since this
    process started] ends the run with a checkpoint like a signal, before a batch system's limit."""
    import signal

    from csph.io.checkpoint import write_checkpoint

    requests = {"stop": None, "checkpoint": False}

    def on_stop(signum, frame):
        requests["stop"] = signal.Signals(signum).name

    def on_checkpoint(signum, frame):
        requests["checkpoint"] = True

    previous = {}
    for sig, handler_ in ((signal.SIGTERM, on_stop), (signal.SIGINT, on_stop),
                          (getattr(signal, "SIGUSR1", None), on_checkpoint)):
        if sig is None:
            continue
        try:
            previous[sig] = signal.signal(sig, handler_)
        except ValueError:  # not the main thread: no signal handling
            pass
    comm = sim.system.comm
    root = comm.rank == 0  # under MPI rank 0 writes the log, the diagnostics and the files
    case = loaded.case
    log = logging.getLogger(f"csph.run.{id(out)}.{comm.rank}")
    log.setLevel(logging.INFO)
    if root:
        (out / "checkpoints").mkdir(exist_ok=True)
        handler = _QuietFileHandler(out / "run.log")
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
    else:
        log.propagate = False
        handler = logging.NullHandler()
    log.addHandler(handler)
    if resume is None:
        log.info("csph %s, case %s from %s", __version__, case.name, loaded.source)
    else:
        log.info("csph %s: restart of case %s from %s (step %d, t = %.6g s)%s", __version__, case.name,
                 resume["checkpoint"], sim.step_count, sim.time,
                 "; overrides " + " ".join(loaded.overrides) if loaded.overrides else "")
    try:
        if comm.parallel:
            log.info("%d MPI ranks, %d numba thread(s) each", comm.size, _threads())
        log.info("particles: %s; set-up and compilation %.2f s", sim.particle_counts(), setup_s)
        for warning in warnings or []:
            log.warning(warning)
        if resume is None:
            for note in sim.scene.notes:
                log.warning(note)
        fill = FillMeasures(case, sim.scene)
        sim.scene.release_particles()  # the state holds this rank's share; the whole scene is not needed again
        extra = [c for c in fill.columns() if c[0].startswith("inlet")]
        diag = None

        def open_diagnostics():
            nonlocal diag
            if resume is None:
                diag = DiagnosticsWriter(out / "diagnostics.csv", extra)
            else:
                _truncate_after(out, resume["step"], resume["snapshot_index"])
                diag = DiagnosticsWriter(out / "diagnostics.csv", extra, append=True)

        on_root(comm, open_diagnostics)
        snap_index = 0 if resume is None else resume["snapshot_index"]
        kept: list[Path] = sorted((out / "checkpoints").glob("checkpoint_*.h5")) if root else []
        last_wall_checkpoint = _time.perf_counter()
        limit = None
        if max_wall_time is not None:
            limit = WallTimeLimit(max_wall_time, sim.particle_count * _checkpoint_bytes_per_row(sim.state),
                                  comm.parallel)
            log.info("wall-time limit %g s from the process start (%.1f s ago): the run stops with a checkpoint "
                     "once less than the checkpoint's write (estimated %.1f s) and the last step are left",
                     max_wall_time, process_age(), limit.write_seconds)

        def checkpoint():
            nonlocal last_wall_checkpoint
            path = out / "checkpoints" / f"checkpoint_{sim.step_count:09d}.h5"
            started = _time.perf_counter()
            write_checkpoint(path, sim, loaded.resolved_yaml(), {"snapshot_index": snap_index,
                                                                 "wall_seconds": _time.perf_counter() - wall0})
            if limit is not None:
                limit.checkpoint_took(_time.perf_counter() - started)

            def keep_latest():
                if path not in kept:
                    kept.append(path)
                # only after the new one is safely on disk do the oldest go
                while len(kept) > case.output.checkpoints_kept:
                    kept.pop(0).unlink(missing_ok=True)

            on_root(comm, keep_latest)
            last_wall_checkpoint = _time.perf_counter()
            log.info("checkpoint %s: step %d, t = %.6g s", path.name, sim.step_count, sim.time)

        def write_outputs(snapshot: bool):
            nonlocal snap_index
            view = _output_view(sim)  # the whole run's particles (gathered on rank 0 under MPI)
            outside = (sim.system.neighbours.outside if not comm.parallel
                       else int(comm.sum(len(guard_outside(sim.state, sim.system.grid)))))

            def write():
                row = {"step": sim.step_count, "time": sim.time, "dt": sim.dt,
                       "wall_seconds": _time.perf_counter() - wall0}
                row.update(measure(view, sim.options.rest_density))
                row.update(inflow_measures(sim.inflow))
                row.update(fill.measure(view, outside, sim.time))
                diag.write(row)
                if snapshot:
                    name = snapshot_name(snap_index)
                    write_snapshot(out / "snapshots" / name, view, sim.time, sim.step_count, sim.dt, case.name)
                    log.info("snapshot %s: step %d, t = %.6g s", name, sim.step_count, sim.time)

            on_root(comm, write)
            if snapshot:
                snap_index += 1

        if resume is None:
            write_outputs(True)
        schedule = _output_schedule(case.time.end, case.output.every,
                                    case.output.diagnostics_every or case.output.every)
        schedule = [(t, snap) for t, snap in schedule if t > sim.time * (1 + 1e-12) + 1e-300]
        checkpoint_times = (_output_times(case.time.end, case.output.checkpoint_every)
                            if case.output.checkpoint_every else [])
        wall_every = case.output.checkpoint_wall_every
        max_steps = sim.options.max_steps
        bar = Progress(case.time.end, sim.particle_count, enabled=progress and root, start_step=sim.step_count,
                       start_time=sim.time)
        if comm.parallel:
            sim.integrator.external_flags = lambda: [
                1.0 if requests["stop"] else 0.0, 1.0 if requests["checkpoint"] else 0.0,
                1.0 if (root and wall_every is not None
                        and _time.perf_counter() - last_wall_checkpoint >= wall_every) else 0.0]
        loop0 = _time.perf_counter()
        step0 = sim.step_count

        warned = {"density": False}

        def on_step(s):
            # one process knows its count; under MPI the bar keeps the start's (a count needs a reduction)
            bar.update(s.step_count, s.time, s.dt, particles=None if comm.parallel else s.state.n_owned)
            threshold = case.guard.density_warning
            if threshold is not None and not warned["density"] and s.integrator.density_error > threshold:
                # the integrator's error is global (reduced over the ranks), so every rank agrees
                warned["density"] = True
                text = (f"the density error reached {s.integrator.density_error:.3g} at step {s.step_count}, "
                        f"t = {s.time:.6g} s, above guard.density_warning = {threshold:g}: the flow is more "
                        f"compressible than weakly compressible SPH intends (Mach number max|u| / c0 = "
                        f"{s.integrator.umax / sim.options.sound_speed:.3g}); raise equation_of_state.sound_speed "
                        f"or refine. The run goes on; guard.density_error = {case.guard.density_error} stops it.")
                log.warning(text)
                if root:
                    print(f"warning: {text}", file=sys.stderr)
            wall_due = wall_every is not None and _time.perf_counter() - last_wall_checkpoint >= wall_every
            if limit is not None:
                limit.step_done()
                if limit.due():
                    requests["stop"] = requests["stop"] or limit.reason()
            stop = requests["stop"]
            do_checkpoint = requests["checkpoint"]
            if comm.parallel:
                # act only on what the step's reduction carried (external_flags below), so that a signal to
                # any rank, or rank 0's clock, acts on every rank at the same step; a request that came
                # after the reduction is carried by the next one
                flags = s.integrator.external
                stop = (requests["stop"] or "a signal to another rank") if flags[0] else None
                do_checkpoint = bool(flags[1])
                wall_due = bool(flags[2])
            if do_checkpoint:
                requests["checkpoint"] = False
                checkpoint()
            elif wall_due:
                checkpoint()
            if stop:
                checkpoint()
                raise _StopRequested(stop)

        stopped_by = None
        try:
            for t, snapshot in schedule:
                # checkpoints at their own times: the steps land on them, as on output times
                for tc in [tc for tc in checkpoint_times if sim.time * (1 + 1e-12) < tc < t * (1 - 1e-12)]:
                    sim.advance_to(tc, on_step=on_step)
                    checkpoint()
                sim.advance_to(t, on_step=on_step)
                stopped = max_steps is not None and sim.step_count >= max_steps
                # a run cut short by time.max_steps ends with a snapshot of its last state
                write_outputs(snapshot or stopped)
                if any(abs(tc - t) <= 1e-9 * max(t, 1e-300) for tc in checkpoint_times):
                    checkpoint()
                if stopped:
                    if sim.time < case.time.end * (1 - 1e-12):
                        log.info("stopped by time.max_steps = %d at t = %.6g s, before the end time %.6g s",
                                 max_steps, sim.time, case.time.end)
                    break
            bar.update(sim.step_count, sim.time, sim.dt, force=True)
            last = comm.bcast(kept[-1].name if kept else None)
            if last != f"checkpoint_{sim.step_count:09d}.h5":
                checkpoint()  # the last state, so that a longer run can continue from it
        except _StopRequested as e:
            stopped_by = str(e)
        except BlowUp as e:
            crash = out / f"crash_step_{sim.step_count:09d}.h5"
            view = _output_view(sim)
            on_root(comm, lambda: write_snapshot(crash, view, sim.time, sim.step_count, sim.dt, case.name))
            e.add(f"Crash snapshot of the last state: {crash}.")
            kept = comm.bcast(kept)
            if kept:
                e.add(f"The last good checkpoint, {kept[-1]}, is kept: after a change to the step "
                      f"(--set time.acoustic_factor=..., time.step=...) or the guard (--set guard....), "
                      f"continue with: csph restart {out} --set ...")
            else:
                e.add("No checkpoint was written before the failure; set output.checkpoint_every to resume "
                      "a long run from near the failure.")
            raise
        finally:
            bar.close()
            if diag is not None:
                diag.close()
        if comm.parallel:
            timers = ", ".join(f"{k} {v:.3g} s" for k, v in comm.timers.items())
            log.info("MPI rank %d: %d reductions in %d steps, %d neighbour-list builds; %s", comm.rank,
                     comm.reductions, sim.step_count - step0, sim.system.neighbours.builds, timers)
        if stopped_by is not None:
            name = f"checkpoint_{sim.step_count:09d}.h5"
            message = (f"stopped by {stopped_by} at step {sim.step_count}, t = {sim.time:.6g} s, with a checkpoint "
                       f"({name}); continue with: csph restart {out}")
            log.info(message)
            if root:
                print(message)
            return out
        loop_s = _time.perf_counter() - loop0
        steps = sim.step_count - step0
        rate = steps * sim.particle_count / loop_s if loop_s > 0 else float("nan")
        summary = (f"finished: {steps} steps to t = {sim.time:.6g} s in {loop_s:.1f} s "
                   f"({rate:.3g} particle-steps/s; set-up {setup_s:.1f} s); output in {out}")
        log.info(summary)
        if root:
            print(summary)
    except OSError as e:
        if root:
            _remove_partial_writes(out)
        if sorted((out / "checkpoints").glob("checkpoint_*.h5")):
            then = (f"The snapshots and checkpoints written before are kept; free space or fix the permissions, "
                    f"then continue with csph restart {out}.")
        else:  # nothing to restart from: the same run again
            import shlex

            sets = [f"--set {shlex.quote(o)}" for o in loaded.overrides]
            again = " ".join(["csph run", shlex.quote(loaded.name), *sets, "-o", shlex.quote(str(out)), "--overwrite"])
            then = (f"The snapshots written before are kept, but no checkpoint was written yet, so there is nothing "
                    f"to restart from; free space or fix the permissions, then start again with {again}.")
        message = (f"output: writing into {out} failed at step {sim.step_count}, t = {sim.time:.6g} s: "
                   f"{e.strerror or e}{f' ({e.filename})' if getattr(e, 'filename', None) else ''}. {then}")
        log.error("run stopped: %s", message)
        error = OutputError(message)
        error.collective = comm.parallel  # on_root raised it on every rank
        raise error from None
    except CsphError as e:
        log.error("run stopped: %s", e)
        raise
    except Exception as e:  # noqa: BLE001 - a fault in csph: recorded in run.log, reported as an InternalError
        error = _internal_error(e, sim, out, comm.rank if comm.parallel else None)
        trace = "".join(traceback.format_exception(e)).rstrip("\n").replace("\n", "\n| ")
        if root:
            log.error("run stopped: %s\n| %s", error.message, trace)
        else:
            # only rank 0 holds run.log open; a rank that fails alone says so there before the job is aborted
            with open(out / "run.log", "a") as record:
                stamp = logging.Formatter().formatTime(logging.makeLogRecord({}))
                record.write(f"{stamp} ERROR run stopped: {error.message}\n| {trace}\n")
        raise error from e
    finally:
        log.removeHandler(handler)
        handler.close()
        for sig, old_handler in previous.items():
            signal.signal(sig, old_handler)
    return out
