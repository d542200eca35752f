"""`csph run`: a Simulation with snapshots, diagnostics, a log and progress."""

from __future__ import annotations

import logging
import os
import sys
import time as _time
import traceback
from pathlib import Path

import numpy as np

from csph import __version__
from csph.engine.guard import BlowUp
from csph.engine.guard import outside_rows as guard_outside
from csph.engine.restore import (ALLOWED_ON_RESTART, _allowed_on_restart, latest_checkpoint, read_restart,  # noqa: F401
                                 restart_notes, restore_simulation, truncate_after, write_restart_case)
from csph.engine.simulation import Simulation
from csph.errors import CaseError, CsphError, InternalError, OutputError
from csph.parallel.serial import SerialCommunicator
from csph.io.diagnostics import inflow_measures, DiagnosticsWriter, measure
from csph.io.output import check_output_dir, prepare_output_dir
from csph.io.progress import Progress
from csph.io.snapshots import OUTPUT_ROWS, snapshot_name, write_snapshot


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


def run_case(loaded, output_dir: Path | None = None, overwrite: bool = False, progress: bool = True,
             warnings: list[str] | None = None, max_wall_time: float | None = None, comm=None,
             measures=None) -> Path:
    """Run a loaded case into its output folder; `warnings` from the case checks go into the log.
    `comm`: the MpiCommunicator when this is one of several ranks (rank 0 writes the files).
    `measures`: a factory (case, scene) -> an object with columns() and measure(state, outside, time), the
    case-specific measures of each diagnostics row (csph.analysis.fill.FillMeasures); None: none."""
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
        sim = Simulation(case, comm=comm)
    except CaseError as e:
        raise CaseError(loaded.locate(e.messages)) from None
    _check_rank_count(comm, sim)
    setup_s = _time.perf_counter() - wall0
    _report_setup(comm, sim, setup_s, case.time.end)

    def prepare():
        prepare_output_dir(out, overwrite, ("snapshots", "checkpoints"), keep=keep)
        (out / "case.yaml").write_text(loaded.resolved_yaml())

    on_root(comm, prepare)
    return _run(sim, loaded, out, wall0, setup_s, progress, warnings, resume=None, max_wall_time=max_wall_time,
                measures=measures)


def _report_setup(comm, sim, setup_s: float, end: float) -> None:
    """Say, before the first step, what the set-up and compilation took: on a first run it is most of
    the wait before the progress starts."""
    count = sim.particle_count  # a reduction under MPI: every rank takes part
    if comm.rank == 0:
        print(f"set-up and compilation took {setup_s:.1f} s; stepping {count:,} particles to t = {end:g} s",
              flush=True)


def on_root(comm, action):
    """Run `action` on rank 0 only; what it raises (a CsphError, an OSError) is raised on every rank alike,
    so that no rank goes on waiting for one that has stopped."""
    return comm.on_root(action)


def _check_same_case(comm, loaded) -> None:
    import hashlib

    digest = hashlib.sha256(loaded.resolved_yaml().encode()).hexdigest()
    digests = comm.allgather(digest)
    differing = [r for r, d in enumerate(digests) if d != digests[0]]
    if differing:
        raise CaseError([f"{loaded.name}: the ranks read different cases (ranks {differing} differ from rank 0); "
                         f"every rank must read the same case file with the same --set options: check that the "
                         f"file is on a file system every node sees, the same on all of them"])


def _check_rank_count(comm, sim) -> None:
    comm.check_particle_count(sim.particle_count)


def restart_run(run_or_checkpoint: Path, overrides=(), progress: bool = True,
                max_wall_time: float | None = None, comm=None, measures=None) -> Path:
    """Continue a run from a checkpoint in its run folder; only ALLOWED_ON_RESTART may change (`overrides`).
    `measures` as for run_case."""
    comm = comm or SerialCommunicator()
    checkpoint, out, data, loaded = read_restart(run_or_checkpoint, overrides, comm)
    _check_same_case(comm, loaded)
    wall0 = _time.perf_counter()
    sim = restore_simulation(data, loaded.case, comm=comm)
    _check_rank_count(comm, sim)
    setup_s = _time.perf_counter() - wall0
    _report_setup(comm, sim, setup_s, loaded.case.time.end)
    comm.on_root(lambda: write_restart_case(out, loaded))
    notes = restart_notes(data, comm)
    resume = {"checkpoint": checkpoint, "snapshot_index": int(data["snapshot_index"]),
              "wall_seconds": float(data["wall_seconds"]), "step": int(data["step"])}
    return _run(sim, loaded, out, wall0 - float(data["wall_seconds"]), setup_s, progress, notes, resume=resume,
                max_wall_time=max_wall_time, measures=measures)


def _output_view(sim):
    """The state for diagnostics and snapshots: the state itself, or under MPI the gathered one (on
    rank 0; None on the others)."""
    s = sim.state
    carried = s.row_names()
    return sim.system.comm.gathered_state(s, [name for name in OUTPUT_ROWS if name in carried])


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

    def __init__(self, limit: float, checkpoint_bytes: float, request_lag: int):
        """`request_lag`: the steps between a stop request and every rank acting on it (MPI: 1)."""
        self.limit = limit
        self.write_seconds = 1.0 + checkpoint_bytes / CHECKPOINT_WRITE_RATE
        self.steps_to_stop = 1 + request_lag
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


def _internal_error(error: Exception, sim, out: Path, where: str) -> InternalError:
    """The one-paragraph report of a fault in csph during a run: where it stopped, on which rank (`where`,
    the communicator's rank_label()), and what is kept (run.log gets the traceback)."""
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


class _NoMeasures:
    """The measures of a run whose caller hands in none: no extra columns; of the standard fill columns,
    the particles that left the region count as lost (which walls' solid sides hold is the fill
    measures' to test) and the fill fraction is not measured (NaN)."""

    def __init__(self, case, scene):
        pass

    def columns(self) -> list[tuple[str, str]]:
        return []

    def measure(self, state, outside: int, time: float) -> dict:
        return {"lost_particles": int(outside), "fill_fraction": float("nan")}


class _Outputs:
    """The output times: a diagnostics row and, at snapshot times, a snapshot of the whole run's particles
    (gathered on rank 0 under MPI, which writes the files). `measures` (made by the caller's factory from
    the case and the scene, csph.analysis.fill.FillMeasures for `csph run`) add their columns."""

    def __init__(self, sim, loaded, out: Path, wall0: float, measures, resume, log):
        self.sim, self.case, self.out, self.wall0, self.log = sim, loaded.case, out, wall0, log
        self.comm = sim.system.comm
        self.measures = measures
        self.diagnostics = None
        self.snapshot_index = 0 if resume is None else resume["snapshot_index"]
        extra = [c for c in measures.columns() if c[0].startswith("inlet")]

        def open_diagnostics():
            if resume is None:
                self.diagnostics = DiagnosticsWriter(out / "diagnostics.csv", extra)
            else:
                truncate_after(out, resume["step"], resume["snapshot_index"])
                self.diagnostics = DiagnosticsWriter(out / "diagnostics.csv", extra, append=True)

        self.comm.on_root(open_diagnostics)

    def write(self, snapshot: bool) -> None:
        sim = self.sim
        view = _output_view(sim)  # the whole run's particles (gathered on rank 0 under MPI)
        outside = self.comm.count_outside(sim.system.neighbours, lambda: len(guard_outside(sim.state, sim.system.grid)))

        def write():
            row = {"step": sim.step_count, "time": sim.time, "dt": sim.dt,
                   "wall_seconds": _time.perf_counter() - self.wall0}
            row.update(measure(view, sim.options.rest_density))
            row.update(inflow_measures(sim.inflow))
            row.update(self.measures.measure(view, outside, sim.time))
            self.diagnostics.write(row)
            if snapshot:
                name = snapshot_name(self.snapshot_index)
                write_snapshot(self.out / "snapshots" / name, view, sim.time, sim.step_count, sim.dt, self.case.name)
                self.log.info("snapshot %s: step %d, t = %.6g s", name, sim.step_count, sim.time)

        self.comm.on_root(write)
        if snapshot:
            self.snapshot_index += 1

    def crash_snapshot(self) -> Path:
        sim = self.sim
        crash = self.out / f"crash_step_{sim.step_count:09d}.h5"
        view = _output_view(sim)
        self.comm.on_root(lambda: write_snapshot(crash, view, sim.time, sim.step_count, sim.dt, self.case.name))
        return crash

    def close(self) -> None:
        if self.diagnostics is not None:
            self.diagnostics.close()


class _Checkpoints:
    """Checkpoints, and their rotation: only after a new one is safely on disk do the oldest go, so that
    output.checkpoints_kept remain."""

    def __init__(self, sim, loaded, out: Path, wall0: float, outputs: _Outputs, log):
        from csph.io.checkpoint import write_checkpoint

        self.write_checkpoint = write_checkpoint
        self.sim, self.loaded, self.out, self.wall0, self.outputs, self.log = sim, loaded, out, wall0, outputs, log
        self.comm = sim.system.comm
        self.kept: list[Path] = sorted((out / "checkpoints").glob("checkpoint_*.h5")) if self.comm.rank == 0 else []
        self.last_written = _time.perf_counter()  # for output.checkpoint_wall_every
        self.limit: WallTimeLimit | None = None  # told how long each write took

    def name(self) -> str:
        return f"checkpoint_{self.sim.step_count:09d}.h5"

    def write(self) -> None:
        sim = self.sim
        path = self.out / "checkpoints" / self.name()
        started = _time.perf_counter()
        self.write_checkpoint(path, sim, self.loaded.resolved_yaml(),
                              {"snapshot_index": self.outputs.snapshot_index,
                               "wall_seconds": _time.perf_counter() - self.wall0})
        if self.limit is not None:
            self.limit.checkpoint_took(_time.perf_counter() - started)

        def keep_latest():
            if path not in self.kept:
                self.kept.append(path)
            while len(self.kept) > self.loaded.case.output.checkpoints_kept:
                self.kept.pop(0).unlink(missing_ok=True)

        self.comm.on_root(keep_latest)
        self.last_written = _time.perf_counter()
        self.log.info("checkpoint %s: step %d, t = %.6g s", path.name, sim.step_count, sim.time)

    def write_unless_written(self) -> None:
        """A checkpoint of the last state, so that a longer run can continue from it (unless the last one
        written holds it)."""
        last = self.comm.bcast(self.kept[-1].name if self.kept else None)
        if last != self.name():
            self.write()

    def latest(self) -> Path | None:
        """The newest checkpoint kept (every rank alike)."""
        kept = self.comm.bcast(self.kept)
        return kept[-1] if kept else None


class _StopRequests:
    """Requests from outside the run: SIGTERM and SIGINT stop it after the current step with a checkpoint,
    SIGUSR1 asks for a checkpoint; --max-wall-time stops it like a signal and output.checkpoint_wall_every
    asks for a checkpoint by the wall clock (rank 0's). Under MPI the flags travel in the step's reduction
    (csph.parallel.step_plan), so that every rank acts on them at the same step."""

    def __init__(self):
        import signal

        self.stop: str | None = None
        self.checkpoint = False
        self.checkpoints: _Checkpoints | None = None
        self.limit: WallTimeLimit | None = None
        self.wall_every: float | None = None
        self.root = True

        def on_stop(signum, frame):
            self.stop = signal.Signals(signum).name

        def on_checkpoint(signum, frame):
            self.checkpoint = True

        self.previous = {}
        for sig, handler in ((signal.SIGTERM, on_stop), (signal.SIGINT, on_stop),
                             (getattr(signal, "SIGUSR1", None), on_checkpoint)):
            if sig is None:
                continue
            try:
                self.previous[sig] = signal.signal(sig, handler)
            except ValueError:  # not the main thread: no signal handling
                pass

    def watch(self, checkpoints: _Checkpoints, wall_every: float | None, limit: WallTimeLimit | None,
              root: bool) -> None:
        self.checkpoints, self.wall_every, self.limit, self.root = checkpoints, wall_every, limit, root
        checkpoints.limit = limit

    def flags(self) -> list[float]:
        """This rank's requests: stop, checkpoint, a wall-clock checkpoint due (rank 0's clock)."""
        return [1.0 if self.stop else 0.0, 1.0 if self.checkpoint else 0.0,
                1.0 if (self.root and self.wall_every is not None
                        and _time.perf_counter() - self.checkpoints.last_written >= self.wall_every) else 0.0]

    def after_step(self, sim) -> None:
        if self.limit is not None:
            self.limit.step_done()
            if self.limit.due():
                self.stop = self.stop or self.limit.reason()
        # (MPI) act only on what the step's reduction carried: a request that came after it is carried by
        # the next one
        flags = sim.system.step_plan.agreed_flags(self.flags())
        stop = (self.stop or "a signal to another rank") if flags[0] else None
        if flags[1]:
            self.checkpoint = False
            self.checkpoints.write()
        elif flags[2]:
            self.checkpoints.write()
        if stop:
            self.checkpoints.write()
            raise _StopRequested(stop)

    def close(self) -> None:
        import signal

        for sig, old_handler in self.previous.items():
            signal.signal(sig, old_handler)


class _ProgressLine:
    """The progress line on rank 0's terminal."""

    def __init__(self, sim, case, enabled: bool):
        self.bar = Progress(case.time.end, sim.particle_count, enabled=enabled, start_step=sim.step_count,
                            start_time=sim.time)
        self.comm = sim.system.comm

    def after_step(self, sim) -> None:
        # one process knows its count; under MPI the bar keeps the start's (a count needs a reduction)
        self.bar.update(sim.step_count, sim.time, sim.dt, particles=self.comm.known_total(sim.state.n_owned))

    def finish(self, sim) -> None:
        self.bar.update(sim.step_count, sim.time, sim.dt, force=True)

    def close(self) -> None:
        self.bar.close()


class _DensityWarning:
    """guard.density_warning: one warning, in the log and on rank 0's terminal, the first time the density
    error passes it."""

    def __init__(self, case, log, root: bool):
        self.case, self.log, self.root = case, log, root
        self.warned = False

    def after_step(self, sim) -> None:
        threshold = self.case.guard.density_warning
        error = sim.integrator.density_error
        if threshold is None or self.warned or not error > threshold:
            return
        # the integrator's error is global (reduced over the ranks), so every rank agrees
        self.warned = True
        text = (f"the density error reached {error:.3g} at step {sim.step_count}, "
                f"t = {sim.time:.6g} s, above guard.density_warning = {threshold:g}: the flow is more "
                f"compressible than weakly compressible SPH intends (Mach number max|u| / c0 = "
                f"{sim.integrator.umax / sim.options.sound_speed:.3g}); raise equation_of_state.sound_speed "
                f"or refine. The run goes on; guard.density_error = {self.case.guard.density_error} stops it.")
        self.log.warning(text)
        if self.root:
            print(f"warning: {text}", file=sys.stderr)


def _open_log(sim, out: Path):
    """The run's logger and its handler: run.log on rank 0, nothing on the other ranks."""
    comm = sim.system.comm
    log = logging.getLogger(f"csph.run.{id(out)}.{comm.rank}")
    log.setLevel(logging.INFO)
    if comm.rank == 0:
        (out / "checkpoints").mkdir(exist_ok=True)
        handler = _QuietFileHandler(out / "run.log")
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
    else:
        log.propagate = False
        handler = logging.NullHandler()
    log.addHandler(handler)
    return log, handler


def _step_through(sim, case, parts, outputs: _Outputs, checkpoints: _Checkpoints, log) -> None:
    """Step to each output time in turn, with the checkpoints at their own times (the steps land on both)
    and the parts' after_step after every step."""
    def on_step(s):
        for part in parts:
            part.after_step(s)

    schedule = _output_schedule(case.time.end, case.output.every, case.output.diagnostics_every or case.output.every)
    schedule = [(t, snap) for t, snap in schedule if t > sim.time * (1 + 1e-12) + 1e-300]
    checkpoint_times = (_output_times(case.time.end, case.output.checkpoint_every)
                        if case.output.checkpoint_every else [])
    max_steps = sim.options.max_steps
    for t, snapshot in schedule:
        for tc in [tc for tc in checkpoint_times if sim.time * (1 + 1e-12) < tc < t * (1 - 1e-12)]:
            sim.advance_to(tc, on_step=on_step)
            checkpoints.write()
        sim.advance_to(t, on_step=on_step)
        stopped = max_steps is not None and sim.step_count >= max_steps
        # a run cut short by time.max_steps ends with a snapshot of its last state
        outputs.write(snapshot or stopped)
        if any(abs(tc - t) <= 1e-9 * max(t, 1e-300) for tc in checkpoint_times):
            checkpoints.write()
        if stopped:
            if sim.time < case.time.end * (1 - 1e-12):
                log.info("stopped by time.max_steps = %d at t = %.6g s, before the end time %.6g s",
                         max_steps, sim.time, case.time.end)
            break


def _run(sim, loaded, out: Path, wall0: float, setup_s: float, progress: bool, warnings, resume,
         max_wall_time: float | None = None, measures=None) -> Path:
    """The run loop: steps through the output times, with its parts (outputs, checkpoints, stop requests,
    progress) acting after each step. SIGTERM and SIGINT finish the current step, write a checkpoint and end
    the run (exit 0, with how to resume); SIGUSR1 writes a checkpoint and goes on; `max_wall_time` [s since
    this process started] ends the run with a checkpoint like a signal, before a batch system's limit.
    `measures`: a factory (case, scene) -> the case-specific measures of each diagnostics row."""
    stops = _StopRequests()
    comm = sim.system.comm
    root = comm.rank == 0  # under MPI rank 0 writes the log, the diagnostics and the files
    case = loaded.case
    log, handler = _open_log(sim, out)
    if resume is None:
        log.info("csph %s, case %s from %s", __version__, case.name, loaded.source)
    else:
        log.info("csph %s: restart of case %s from %s (step %d, t = %.6g s)%s", __version__, case.name,
                 resume["checkpoint"], sim.step_count, sim.time,
                 "; overrides " + " ".join(loaded.overrides) if loaded.overrides else "")
    try:
        if comm.setup_note():
            log.info("%s", comm.setup_note())
        log.info("particles: %s; set-up and compilation %.2f s", sim.particle_counts(), setup_s)
        for warning in warnings or []:
            log.warning(warning)
        if resume is None:
            for note in sim.scene.notes:
                log.warning(note)
        case_measures = (measures or _NoMeasures)(case, sim.scene)
        sim.scene.release_particles()  # the state holds this rank's share; the whole scene is not needed again
        outputs = _Outputs(sim, loaded, out, wall0, case_measures, resume, log)
        checkpoints = _Checkpoints(sim, loaded, out, wall0, outputs, log)
        limit = None
        if max_wall_time is not None:
            limit = WallTimeLimit(max_wall_time, sim.particle_count * _checkpoint_bytes_per_row(sim.state),
                                  sim.system.step_plan.request_lag)
            log.info("wall-time limit %g s from the process start (%.1f s ago): the run stops with a checkpoint "
                     "once less than the checkpoint's write (estimated %.1f s) and the last step are left",
                     max_wall_time, process_age(), limit.write_seconds)
        stops.watch(checkpoints, case.output.checkpoint_wall_every, limit, root)
        if resume is None:
            outputs.write(True)
        line = _ProgressLine(sim, case, enabled=progress and root)
        # the run loop's requests, which under MPI travel in the step's reduction
        sim.integrator.external_flags = stops.flags
        parts = (line, _DensityWarning(case, log, root), stops)
        loop0 = _time.perf_counter()
        step0 = sim.step_count
        stopped_by = None
        try:
            _step_through(sim, case, parts, outputs, checkpoints, log)
            line.finish(sim)
            checkpoints.write_unless_written()
        except _StopRequested as e:
            stopped_by = str(e)
        except BlowUp as e:
            e.add(f"Crash snapshot of the last state: {outputs.crash_snapshot()}.")
            latest = checkpoints.latest()
            if latest is not None:
                e.add(f"The last good checkpoint, {latest}, is kept: after a change to the step "
                      f"(--set time.acoustic_factor=..., time.step=...) or the guard (--set guard....), "
                      f"continue with: csph restart {out} --set ...")
            else:
                e.add("No checkpoint was written before the failure; set output.checkpoint_every to resume "
                      "a long run from near the failure.")
            raise
        finally:
            line.close()
            outputs.close()
        summary_note = comm.summary_note(sim.step_count - step0, sim.system.neighbours.builds)
        if summary_note:
            log.info("%s", summary_note)
        if stopped_by is not None:
            message = (f"stopped by {stopped_by} at step {sim.step_count}, t = {sim.time:.6g} s, with a checkpoint "
                       f"({checkpoints.name()}); continue with: csph restart {out}")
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
        error.collective = True  # on_root raised it on every rank
        raise error from None
    except CsphError as e:
        log.error("run stopped: %s", e)
        raise
    except Exception as e:  # noqa: BLE001 - a fault in csph: recorded in run.log, reported as an InternalError
        error = _internal_error(e, sim, out, comm.rank_label())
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
        stops.close()
    return out
