"""`csph bench --case CASE` and `csph bench --from RUN_OR_CHECKPOINT`: the step loop of a scene itself
(a filling jet, a partly filled mould), not of the bench box at rest.

The simulation is built in this process, from the case or in the state of a checkpoint (as `csph restart`
restores it), takes `warmup` untimed steps (compilation, the first neighbour-list build), then `steps`
timed ones. Nothing is written. The time of the timed steps is split into parts by wrapping attributes of
this one System object (never the production step): the compiled pair loops, the neighbour refresh and,
where the System has one, the implicit viscous solver (its `solve`, `prepare` and `apply`); the rest is what is left (the integrator's
passes, the equation of state, inflow, the guard's checks).
"""

from __future__ import annotations

import json
import time
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from csph.errors import CaseError, CsphError
from csph.sph.kinds import FLUID

# the System's compiled passes over the pairs of the neighbour list (csph.engine.system)
PAIR_LOOPS = ("rates", "gradient_rates", "momentum_rates", "wall_values", "correction_matrices", "density_gradient")
PARTS = ("pair_loops", "neighbour_search", "viscous_solver")


class PartTimer:
    """Time spent in wrapped callables, by part. A call made inside another wrapped call counts to its
    own part only, so the parts never overlap."""

    def __init__(self):
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self._inner: list[float] = []  # per open call: the time of the wrapped calls inside it

    def wrap(self, part: str, func, after=None):
        """`func` timed into `part`; `after()` is called after each call (outside the timing)."""

        def timed(*args, **kwargs):
            self._inner.append(0.0)
            t0 = time.perf_counter()
            try:
                return func(*args, **kwargs)
            finally:
                elapsed = time.perf_counter() - t0
                inner = self._inner.pop()
                self.seconds[part] += elapsed - inner
                self.calls[part] += 1
                if self._inner:
                    self._inner[-1] += elapsed
                if after is not None:
                    after()

        return timed


class SolverIterations:
    """The iteration counts a solver reports after each solve (its `iterations` attribute, if it has one)."""

    def __init__(self, solver):
        self.solver = solver
        self.counts: list[float] = []

    def __call__(self):
        value = getattr(self.solver, "iterations", None)
        if isinstance(value, (int, float, np.integer, np.floating)):
            self.counts.append(float(value))


def instrument(system, timer: PartTimer):
    """Wrap the System's pair loops, its neighbour refresh and its viscous solver's solve (if it has one) in
    `timer`'s wrappers, on this object only; return (the solver's iteration counts or None, undo)."""
    wrapped = []
    for name in PAIR_LOOPS:
        func = getattr(system, name, None)
        if callable(func):
            wrapped.append((system, name, name in vars(system), func))
            setattr(system, name, timer.wrap("pair_loops", func))
    wrapped.append((system, "refresh_neighbours", "refresh_neighbours" in vars(system), system.refresh_neighbours))
    system.refresh_neighbours = timer.wrap("neighbour_search", system.refresh_neighbours)
    iterations = None
    solver = getattr(system, "viscous_solver", None)
    if solver is not None and callable(getattr(solver, "solve", None)):
        try:
            before = (solver, "solve", "solve" in vars(solver), solver.solve)
            iterations = SolverIterations(solver)
            solver.solve = timer.wrap("viscous_solver", solver.solve, after=iterations)
            wrapped.append(before)
            # the operator's set-up and its applications outside the solves (the stages' right-hand sides)
            for name in ("prepare", "apply"):
                func = getattr(solver, name, None)
                if callable(func):
                    wrapped.append((solver, name, name in vars(solver), func))
                    setattr(solver, name, timer.wrap("viscous_solver", func))
        except (AttributeError, TypeError):  # a solver whose attributes cannot be set: left untimed
            iterations = None

    def undo():
        for owner, name, own, func in reversed(wrapped):
            if own:
                setattr(owner, name, func)
            else:
                delattr(owner, name)

    return iterations, undo


def binding_limit(sim) -> str:
    """Which limit set the step just taken: the fixed step, or the tightest of the limits it was chosen from."""
    if sim.options.fixed_step is not None:
        return "fixed (time.step)"
    limits = sim.limits_at_step_start or sim.integrator.step_limits()
    return min(limits, key=limits.__getitem__)


def fluid_count(sim) -> int:
    s = sim.state
    return int(np.count_nonzero(s.kind[: s.n_owned] == FLUID))


def measure(sim, steps: int, warmup: int) -> dict:
    """Take `warmup` untimed steps, then time `steps` steps of `sim`; the bench's figures."""
    import numba

    start_time, start_step = sim.time, sim.step_count
    t0 = time.perf_counter()
    for _ in range(warmup):
        sim.step()
    warmup_seconds = time.perf_counter() - t0
    system = sim.system
    # the neighbour list's relative-motion test first runs once a particle has moved half the skin, which is
    # often within the timed steps: run (and compile) it here, untimed; it changes nothing
    nl = system.neighbours
    s = sim.state
    if (nl.relative and s.n_owned == s.position.shape[0] and nl.reference_position is not None
            and nl.reference_position.shape == s.position.shape):
        nl.relative_motion_within(s.position)
    timer = PartTimer()
    iterations, undo = instrument(system, timer)
    evaluations, builds = system.evaluations, system.neighbours.builds
    timed_from = sim.time
    loop = 0.0
    particles, fluid, dts, bindings = [], [], [], Counter()
    try:
        for _ in range(steps):
            # the counts at the step's start (an inlet adds its layers at the end of a step); counted
            # outside the timing, as the step does not need them
            particles.append(sim.particle_count)
            fluid.append(fluid_count(sim))
            t1 = time.perf_counter()
            sim.step()
            loop += time.perf_counter() - t1
            dts.append(sim.dt)
            bindings[binding_limit(sim)] += 1
    finally:
        undo()
    n_mean, fluid_mean = float(np.mean(particles)), float(np.mean(fluid))
    seconds = {part: timer.seconds.get(part, 0.0) for part in PARTS}
    has_solver = iterations is not None
    rest = loop - sum(seconds.values())
    binding, binding_steps = bindings.most_common(1)[0]
    nl = system.neighbours
    fluid_rows = np.flatnonzero(sim.state.kind[: sim.state.n_owned] == FLUID)
    return {
        "case": sim.case.name,
        "threads": numba.get_num_threads(),
        "integrator": sim.case.time.integrator,
        "start_time": start_time,
        "start_step": start_step,
        "warmup_steps": warmup,
        "warmup_seconds": warmup_seconds,
        "timed_from_time": timed_from,
        "end_time": sim.time,
        "steps": steps,
        "loop_seconds": loop,
        "steps_per_second": steps / loop,
        "particles": n_mean,  # mean over the timed steps (an inlet adds particles)
        "particles_at_start": particles[0],
        "particles_at_end": sim.particle_count,
        "fluid": fluid_mean,
        "particle_steps_per_second": n_mean * steps / loop,
        "fluid_particle_steps_per_second": fluid_mean * steps / loop,
        "bytes_per_particle": (sim.state.nbytes() + nl.nbytes()) / sim.particle_count,
        "neighbours_per_fluid_particle": (float(np.mean(nl.start[fluid_rows + 1] - nl.start[fluid_rows]))
                                          if len(fluid_rows) and nl.start.shape[0] == sim.state.n_owned + 1
                                          else None),
        "dt": float(np.mean(dts)),
        "dt_min": float(np.min(dts)),
        "dt_max": float(np.max(dts)),
        "dt_binding": binding,
        "dt_binding_steps": binding_steps,
        "dt_limits": {k: float(v) for k, v in (sim.limits_at_step_start or {}).items()},
        "evaluations_per_step": (system.evaluations - evaluations) / steps,
        "neighbour_builds": nl.builds - builds,
        "pair_loops_seconds": seconds["pair_loops"],
        "neighbour_search_seconds": seconds["neighbour_search"],
        "viscous_solver_seconds": seconds["viscous_solver"] if has_solver else None,
        "rest_seconds": rest,
        "pair_loops_share": seconds["pair_loops"] / loop,
        "neighbour_search_share": seconds["neighbour_search"] / loop,
        "viscous_solver_share": seconds["viscous_solver"] / loop if has_solver else None,
        "rest_share": rest / loop,
        "viscous_solver_iterations": (float(np.mean(iterations.counts)) if has_solver and iterations.counts
                                      else None),
    }


def load_from(source: Path, sets: tuple[str, ...], case_file: Path | None):
    """(checkpoint file, its attributes, the loaded case) for --from: a checkpoint file, or the latest in a run
    folder's checkpoints. The case is the one the checkpoint ran with `sets` applied, or (`case_file`) that
    file's with `sets`, which may differ from it only as a restart may (csph.engine.restore)."""
    from csph.case.loader import load_case, load_case_text
    from csph.engine.restore import ALLOWED_ON_RESTART, latest_checkpoint, refused_changes
    from csph.io.checkpoint import CheckpointError, read_checkpoint

    source = Path(source)
    if not source.exists():
        raise CsphError(f"--from {source}: no such file or folder; give a run folder that `csph run` wrote with "
                        f"checkpoints (its latest is taken) or a checkpoint file, RUN/checkpoints/checkpoint_*.h5")
    if source.is_dir():
        try:
            checkpoint = latest_checkpoint(source)
        except CsphError as e:
            raise CsphError(f"--from {source}: " + e.message.removeprefix("restart: ")) from None
    else:
        checkpoint = source
    try:
        data = read_checkpoint(checkpoint, load=False)
    except CheckpointError as e:
        raise CsphError(f"--from {source}: {e.message}; give a checkpoint that `csph run` wrote (csph info RUN "
                        f"lists a run's checkpoints and whether they verify)") from None
    if "case_yaml" not in data:
        raise CsphError(f"--from {source}: {checkpoint} holds no case; give a checkpoint that `csph run` wrote")
    where = checkpoint.parent.parent / "case.yaml"
    original = load_case_text(data["case_yaml"], where, ()).case
    if case_file is None:
        loaded = load_case_text(data["case_yaml"], where, sets)
        what = "--set"
    else:
        loaded = load_case(case_file, sets)
        what = f"--case {case_file}"
    refused = refused_changes(original, loaded.case)
    if refused:
        def short(value) -> str:
            text = repr(value)
            return text if len(text) <= 40 else text[:37] + "..."

        shown = "; ".join(f"{path} {short(old)} there, {short(new)} here" for path, old, new in refused[:3])
        more = f"; and {len(refused) - 3} more" if len(refused) > 3 else ""
        raise CsphError(f"{what}: the checkpoint {checkpoint} ran another case ({shown}{more}). Only "
                        f"{', '.join(ALLOWED_ON_RESTART)} may differ from the case a checkpoint ran; give --from "
                        f"alone (it takes the checkpoint's own case) or the case it ran, with the same --set")
    return checkpoint, data, loaded


def build(case_file: Path | None, source: Path | None, sets: tuple[str, ...]):
    """The Simulation to time and where it came from (a case file, or a checkpoint restored as csph restart
    restores it); no file is written."""
    if source is not None:
        from csph.engine.restore import restore_simulation

        checkpoint, data, loaded = load_from(source, sets, case_file)
        try:
            return restore_simulation(data, loaded.case), str(checkpoint)
        except CaseError as e:
            raise CaseError(loaded.locate(e.messages)) from None
    from csph.case.checks import check_case
    from csph.case.loader import load_case
    from csph.engine.simulation import Simulation

    if not Path(case_file).is_file():
        raise CsphError(f"--case {case_file}: case file not found; give the path of a case YAML file, such as "
                        f"cases/quickstart.yaml")
    loaded = load_case(case_file, sets)
    errors, _ = check_case(loaded)
    if errors:
        raise CaseError(errors)
    try:
        return Simulation(loaded.case), str(loaded.source)
    except CaseError as e:
        raise CaseError(loaded.locate(e.messages)) from None


def _share(r: dict, part: str) -> str:
    share = r[f"{part}_share"]
    if share is None:
        return "—"
    return f"{share:.1%} ({r[f'{part}_seconds']:.3g} s)"


def main(case_file: Path | None = None, source: Path | None = None, sets: tuple[str, ...] = (), steps: int = 20,
         warmup: int = 3, threads: int | None = None) -> dict:
    """Build, warm up and time the case or checkpoint; print the figures and, last, their JSON line."""
    import numba
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    if threads is not None:
        # before the set-up: the integrator sizes its work arrays by the thread count
        numba.set_num_threads(threads)
    t0 = time.perf_counter()
    sim, origin = build(case_file, source, tuple(sets))
    setup = time.perf_counter() - t0
    r = measure(sim, steps, warmup)
    r["source"] = origin
    r["setup_seconds"] = setup
    table = Table(title=Text(f"csph bench: {r['case']}, {steps} timed steps from t = {r['timed_from_time']:.6g} s "
                             f"after {warmup} untimed"), show_header=False, box=None, padding=(0, 2))
    table.add_column("what", style="bold", no_wrap=True)
    table.add_column("value", overflow="fold")

    def row(label: str, value: str) -> None:
        table.add_row(Text(label), Text(value))

    row("from", f"{origin} (t = {r['start_time']:.6g} s, step {r['start_step']})")
    row("threads", str(r["threads"]))
    row("particles", f"{r['particles']:,.0f} ({r['fluid']:,.0f} fluid), mean over the timed steps; "
        f"{r['particles_at_start']:,} at their start, {r['particles_at_end']:,} at their end")
    row("steps/s", f"{r['steps_per_second']:.3g} ({r['loop_seconds']:.3g} s for {steps} steps, "
        f"{r['evaluations_per_step']:.0f} evaluation(s) a step)")
    row("particle-steps/s", f"{r['particle_steps_per_second']:.3g} "
        f"(fluid only {r['fluid_particle_steps_per_second']:.3g})")
    row("bytes/particle", f"{r['bytes_per_particle']:.0f}")
    row("time step", f"{r['dt']:.4g} s (from {r['dt_min']:.4g} to {r['dt_max']:.4g}), set by the "
        f"{r['dt_binding']} limit in {r['dt_binding_steps']} of {steps} steps")
    if r["dt_limits"]:
        row("limits (last step)", ", ".join(f"{k} {v:.4g} s" for k, v in r["dt_limits"].items()))
    row("pair loops", _share(r, "pair_loops"))
    row("neighbour search", _share(r, "neighbour_search") + f", {r['neighbour_builds']} rebuild(s)")
    iterations = r["viscous_solver_iterations"]
    row("viscous solver", _share(r, "viscous_solver")
        + (f", {iterations:.3g} iterations a solve" if iterations is not None else ""))
    row("rest", _share(r, "rest"))
    row("start-up", f"set-up {setup:.1f} s, {warmup} untimed step(s) {r['warmup_seconds']:.1f} s")
    Console(highlight=False, soft_wrap=False).print(table)
    print(json.dumps(r))
    return r
