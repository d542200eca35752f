"""The parts of the run loop (csph.engine.run), one job each: the output times (diagnostics rows and
snapshots, with the fill measures the caller hands in), the checkpoints and their rotation, the stop
requests (signals, the wall clock), the progress line and the density warning. After each step the loop
calls each part's after_step in turn; a part ends the run by raising StopRequested."""

from __future__ import annotations

import sys
import time as _time
from pathlib import Path

from csph.engine.guard import outside_rows as guard_outside
from csph.engine.restore import truncate_after
from csph.engine.system import MIRROR_COLUMNS
from csph.engine.viscous_solve import DIAGNOSTICS_COLUMNS as VISCOUS_SOLVE_COLUMNS
from csph.io.diagnostics import DiagnosticsWriter, inflow_measures, measure
from csph.io.progress import Progress
from csph.io.snapshots import OUTPUT_ROWS, snapshot_name, write_snapshot


def output_times(end: float, every: float):
    n = int(round(end / every))
    times = [k * every for k in range(1, n + 1) if k * every < end * (1 - 1e-12)]
    times.append(end)
    return times


def output_schedule(end: float, snapshot_every: float, diagnostics_every: float) -> list[tuple[float, bool]]:
    """(time, write a snapshot) for every output time after t = 0, in order.

    Snapshot and diagnostics times that differ only by rounding (0.1 * 3 and 0.02 * 15)
    are one output time, so diagnostics.csv gets one row per output time, not two.
    """
    events = sorted([(t, True) for t in output_times(end, snapshot_every)]
                    + [(t, False) for t in output_times(end, diagnostics_every)])
    tol = 1e-9 * min(snapshot_every, diagnostics_every, end)
    schedule: list[tuple[float, bool]] = []
    for t, snap in events:
        if schedule and t - schedule[-1][0] <= tol:
            schedule[-1] = (max(t, schedule[-1][0]), snap or schedule[-1][1])
        else:
            schedule.append((t, snap))
    return schedule


def output_view(sim):
    """The state for diagnostics and snapshots: the state itself, or under MPI the gathered one (on
    rank 0; None on the others)."""
    s = sim.state
    carried = s.row_names()
    return sim.system.comm.gathered_state(s, [name for name in OUTPUT_ROWS if name in carried])


class StopRequested(Exception):
    """Raised between steps to end a run early with a checkpoint (a signal or the wall-time limit)."""


class NoMeasures:
    """The measures of a run whose caller hands in none: no extra columns; of the standard fill columns,
    the particles that left the region count as lost (which walls' solid sides hold is the fill
    measures' to test) and the fill fraction is not measured (NaN)."""

    def __init__(self, case, scene):
        pass

    def columns(self) -> list[tuple[str, str]]:
        return []

    def measure(self, state, outside: int, time: float) -> dict:
        return {"lost_particles": int(outside), "fill_fraction": float("nan")}


class Outputs:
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
        self.solver = sim.system.viscous_solver
        if self.solver is not None:
            extra += VISCOUS_SOLVE_COLUMNS
        self.mirror_walls = sim.system.mirror_walls
        if self.mirror_walls:
            extra += MIRROR_COLUMNS

        def open_diagnostics():
            if resume is None:
                self.diagnostics = DiagnosticsWriter(out / "diagnostics.csv", extra)
            else:
                truncate_after(out, resume["step"], resume["snapshot_index"])
                self.diagnostics = DiagnosticsWriter(out / "diagnostics.csv", extra, append=True)

        self.comm.on_root(open_diagnostics)

    def write(self, snapshot: bool) -> None:
        sim = self.sim
        view = output_view(sim)  # the whole run's particles (gathered on rank 0 under MPI)
        outside = self.comm.count_outside(sim.system.neighbours, lambda: len(guard_outside(sim.state, sim.system.grid)))

        def write():
            row = {"step": sim.step_count, "time": sim.time, "dt": sim.dt,
                   "wall_seconds": _time.perf_counter() - self.wall0}
            row.update(measure(view, sim.options.rest_density))
            row.update(inflow_measures(sim.inflow))
            row.update(self.measures.measure(view, outside, sim.time))
            if self.solver is not None:
                row.update(self.solver.take_row())
            if self.mirror_walls:
                row.update(sim.system.take_mirror_row())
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
        view = output_view(sim)
        self.comm.on_root(lambda: write_snapshot(crash, view, sim.time, sim.step_count, sim.dt, self.case.name))
        return crash

    def close(self) -> None:
        if self.diagnostics is not None:
            self.diagnostics.close()


class Checkpoints:
    """Checkpoints, and their rotation: only after a new one is safely on disk do the oldest go, so that
    output.checkpoints_kept remain."""

    def __init__(self, sim, loaded, out: Path, wall0: float, outputs: Outputs, log):
        from csph.io.checkpoint import write_checkpoint

        self.write_checkpoint = write_checkpoint
        self.sim, self.loaded, self.out, self.wall0, self.outputs, self.log = sim, loaded, out, wall0, outputs, log
        self.comm = sim.system.comm
        self.kept: list[Path] = sorted((out / "checkpoints").glob("checkpoint_*.h5")) if self.comm.rank == 0 else []
        self.last_written = _time.perf_counter()  # for output.checkpoint_wall_every
        self.limit = None  # the WallTimeLimit (csph.engine.run), told how long each write took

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


class StopRequests:
    """Requests from outside the run: SIGTERM and SIGINT stop it after the current step with a checkpoint,
    SIGUSR1 asks for a checkpoint; --max-wall-time stops it like a signal and output.checkpoint_wall_every
    asks for a checkpoint by the wall clock (rank 0's). Under MPI the flags travel in the step's reduction
    (csph.parallel.step_plan), so that every rank acts on them at the same step."""

    def __init__(self):
        import signal

        self.stop: str | None = None
        self.checkpoint = False
        self.checkpoints: Checkpoints | None = None
        self.limit = None  # the WallTimeLimit (csph.engine.run)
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

    def watch(self, checkpoints: Checkpoints, wall_every: float | None, limit, root: bool) -> None:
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
            raise StopRequested(stop)

    def close(self) -> None:
        import signal

        for sig, old_handler in self.previous.items():
            signal.signal(sig, old_handler)


class ProgressLine:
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


class DensityWarning:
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


def step_through(sim, case, parts, outputs: Outputs, checkpoints: Checkpoints, log) -> None:
    """Step to each output time in turn, with the checkpoints at their own times (the steps land on both)
    and the parts' after_step after every step."""
    def on_step(s):
        for part in parts:
            part.after_step(s)

    schedule = output_schedule(case.time.end, case.output.every, case.output.diagnostics_every or case.output.every)
    schedule = [(t, snap) for t, snap in schedule if t > sim.time * (1 + 1e-12) + 1e-300]
    checkpoint_times = (output_times(case.time.end, case.output.checkpoint_every)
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
