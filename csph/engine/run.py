"""`csph run`: a Simulation with snapshots, diagnostics, a log and progress."""

from __future__ import annotations

import logging
import os
import time as _time
import traceback
from pathlib import Path

import numpy as np

from csph import __version__
from csph.engine.guard import BlowUp
from csph.engine.restore import (ALLOWED_ON_RESTART, _allowed_on_restart, latest_checkpoint, read_restart,  # noqa: F401
                                 restart_notes, restore_simulation, write_restart_case)
from csph.engine.run_parts import (Checkpoints, DensityWarning, NoMeasures, Outputs, ProgressLine, StopRequested,
                                   StopRequests, step_through)
from csph.engine.simulation import Simulation
from csph.errors import CaseError, CsphError, InternalError, OutputError
from csph.io.output import check_output_dir, prepare_output_dir
from csph.parallel.serial import SerialCommunicator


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
    comm.on_root(lambda: check_output_dir(out, overwrite, keep=keep))
    wall0 = _time.perf_counter()
    try:
        sim = Simulation(case, comm=comm)
    except CaseError as e:
        raise CaseError(loaded.locate(e.messages)) from None
    comm.check_particle_count(sim.particle_count)  # (MPI) enough particles for the ranks
    setup_s = _time.perf_counter() - wall0
    _report_setup(comm, sim, setup_s, case.time.end)

    def prepare():
        prepare_output_dir(out, overwrite, ("snapshots", "checkpoints"), keep=keep)
        (out / "case.yaml").write_text(loaded.resolved_yaml())

    comm.on_root(prepare)
    return _run(sim, loaded, out, wall0, setup_s, progress, warnings, resume=None, max_wall_time=max_wall_time,
                measures=measures)


def _report_setup(comm, sim, setup_s: float, end: float) -> None:
    """Say, before the first step, what the set-up and compilation took: on a first run it is most of
    the wait before the progress starts."""
    count = sim.particle_count  # a reduction under MPI: every rank takes part
    if comm.rank == 0:
        print(f"set-up and compilation took {setup_s:.1f} s; stepping {count:,} particles to t = {end:g} s",
              flush=True)


def _check_same_case(comm, loaded) -> None:
    import hashlib

    digest = hashlib.sha256(loaded.resolved_yaml().encode()).hexdigest()
    digests = comm.allgather(digest)
    differing = [r for r, d in enumerate(digests) if d != digests[0]]
    if differing:
        raise CaseError([f"{loaded.name}: the ranks read different cases (ranks {differing} differ from rank 0); "
                         f"every rank must read the same case file with the same --set options: check that the "
                         f"file is on a file system every node sees, the same on all of them"])


def restart_run(run_or_checkpoint: Path, overrides=(), progress: bool = True,
                max_wall_time: float | None = None, comm=None, measures=None) -> Path:
    """Continue a run from a checkpoint in its run folder; only ALLOWED_ON_RESTART may change (`overrides`).
    `measures` as for run_case."""
    comm = comm or SerialCommunicator()
    checkpoint, out, data, loaded = read_restart(run_or_checkpoint, overrides, comm)
    _check_same_case(comm, loaded)
    wall0 = _time.perf_counter()
    sim = restore_simulation(data, loaded.case, comm=comm)
    comm.check_particle_count(sim.particle_count)  # (MPI) enough particles for the ranks
    setup_s = _time.perf_counter() - wall0
    _report_setup(comm, sim, setup_s, loaded.case.time.end)
    comm.on_root(lambda: write_restart_case(out, loaded))
    notes = restart_notes(data, comm)
    resume = {"checkpoint": checkpoint, "snapshot_index": int(data["snapshot_index"]),
              "wall_seconds": float(data["wall_seconds"]), "step": int(data["step"])}
    return _run(sim, loaded, out, wall0 - float(data["wall_seconds"]), setup_s, progress, notes, resume=resume,
                max_wall_time=max_wall_time, measures=measures)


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


def _run(sim, loaded, out: Path, wall0: float, setup_s: float, progress: bool, warnings, resume,
         max_wall_time: float | None = None, measures=None) -> Path:
    """The run loop: steps through the output times, with its parts (outputs, checkpoints, stop requests,
    progress) acting after each step. SIGTERM and SIGINT finish the current step, write a checkpoint and end
    the run (exit 0, with how to resume); SIGUSR1 writes a checkpoint and goes on; `max_wall_time` [s since
    this process started] ends the run with a checkpoint like a signal, before a batch system's limit.
    `measures`: a factory (case, scene) -> the case-specific measures of each diagnostics row."""
    stops = StopRequests()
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
        setup_note = comm.setup_note()  # (MPI) the ranks and their threads
        if setup_note:
            log.info("%s", setup_note)
        log.info("particles: %s; set-up and compilation %.2f s", sim.particle_counts(), setup_s)
        for warning in warnings or []:
            log.warning(warning)
        if resume is None:
            for note in sim.scene.notes:
                log.warning(note)
        case_measures = (measures or NoMeasures)(case, sim.scene)
        sim.scene.release_particles()  # the state holds this rank's share; the whole scene is not needed again
        outputs = Outputs(sim, loaded, out, wall0, case_measures, resume, log)
        checkpoints = Checkpoints(sim, loaded, out, wall0, outputs, log)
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
        line = ProgressLine(sim, case, enabled=progress and root)
        # the run loop's requests, which under MPI travel in the step's reduction
        sim.integrator.external_flags = stops.flags
        parts = (line, DensityWarning(case, log, root), stops)
        loop0 = _time.perf_counter()
        step0 = sim.step_count
        stopped_by = None
        try:
            step_through(sim, case, parts, outputs, checkpoints, log)
            line.finish(sim)
            checkpoints.write_unless_written()
        except StopRequested as e:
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
