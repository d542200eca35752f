"""The blow-up guard: after every step, checks that the state is still a simulation worth continuing.

The cheap measures (largest speed, largest density error, all finite) come from the integrator's pass
over the fluid, and the conformation check is one serial loop, so the guard adds nothing measurable to a
step. Only when a check trips does this module look at individual particles (with numpy: it runs once)
to say which ones, where, and why the run most likely failed.
"""

from __future__ import annotations

import math

import numpy as np

from csph.errors import SimulationError
from csph.sph.kinds import FLUID, RESERVE
from csph.sph.polymer import conformation_check

# how many particles a message names; the rest are counted
NAMED = 5


class BlowUp(SimulationError):
    """A tripped guard check; `check` names it, `particle_ids` are the particles that tripped it."""

    def __init__(self, message: str, check: str, step: int, time: float, particle_ids):
        super().__init__(message)
        self.check = check
        self.step = step
        self.time = time
        self.particle_ids = [int(i) for i in particle_ids]

    def add(self, text: str) -> None:
        """Append a sentence (the crash snapshot's path, the last checkpoint) to the message."""
        self.message = f"{self.message}\n{text}"
        self.args = (self.message,)


def _point(x) -> str:
    return "(" + ", ".join(f"{v:.4g}" for v in x) + ") m"


def _fluid_rows(state) -> np.ndarray:
    return np.flatnonzero(state.kind[: state.n_owned] == FLUID)


def local_weissenberg(state, options) -> np.ndarray:
    """lambda sqrt(2 D:D) per owned particle, lambda the longest relaxation time of the fluid."""
    dim = state.dim
    n = state.n_owned
    grad = state.velocity_gradient[:n].reshape(n, dim, dim)
    rate = 0.5 * (grad + grad.transpose(0, 2, 1))
    shear_rate = np.sqrt(2.0 * np.einsum("nij,nij->n", rate, rate))
    longest = float(options.mode_parameters[:, 1].max())
    return longest * shear_rate


def local_checks(sim) -> list[float]:
    """This rank's guard flags for the step's reduction (MPI): a conformation no longer positive definite,
    particles outside the region. The conformation result is kept for the diagnosis."""
    s = sim.state
    o = sim.options
    if o.viscoelastic:
        sim.last_conformation = conformation_check(s.polymer_stress, o.mode_parameters, s.velocity_gradient,
                                                   s.kind, s.n_owned)
    else:
        sim.last_conformation = (-1, -1, 0.0)
    return [1.0 if sim.last_conformation[0] >= 0 else 0.0, 1.0 if sim.system.neighbours.outside > 0 else 0.0]


def check_state(sim) -> None:
    """Raise BlowUp naming the first check the current state fails, or return."""
    s = sim.state
    it = sim.integrator
    o = sim.options
    guard = sim.case.guard
    if not it.finite:
        raise _blow_up(sim, "non-finite", _non_finite(s),
                       "the state became non-finite (NaN or infinity in velocity, acceleration or density)")
    comm = sim.system.comm
    # (MPI) the verdicts every rank agreed on in the step's reduction; one process, or before the
    # reduction carried them, tests the state itself
    agreed = sim.system.step_plan.checks
    reduced = len(agreed) == 2
    if o.viscoelastic:
        i, mode, wi = sim.last_conformation if reduced else conformation_check(
            s.polymer_stress, o.mode_parameters, s.velocity_gradient, s.kind, s.n_owned)
        if (agreed[0] > 0) if reduced else comm.any(i >= 0):
            raise _blow_up(sim, "conformation", np.array([i] if i >= 0 else [], dtype=np.int64),
                           f"the polymer conformation I + tau/G0 of mode {mode} lost positive-definiteness "
                           f"(local Weissenberg number {wi:.3g} at the first such particle)")
    if (agreed[1] > 0) if reduced else comm.any(sim.system.neighbours.outside > 0):
        rows = outside_rows(s, sim.system.grid)
        raise _blow_up(sim, "left-domain", rows,
                       f"{{count}} particle(s) left the simulation region "
                       f"{_point(sim.system.grid.lower)} to {_point(sim.system.grid.upper)}")
    if guard.density_error is not None and it.density_error > guard.density_error:
        fluid = _fluid_rows(s)
        error = np.abs(s.density[fluid] - o.rest_density) / o.rest_density
        rows = fluid[error > guard.density_error]
        rows = rows[np.argsort(-error[error > guard.density_error], kind="stable")]
        raise _blow_up(sim, "density-error", rows,
                       f"the density error reached {it.density_error:.3g} (|rho - rho0| / rho0), above "
                       f"guard.density_error = {guard.density_error:g}")
    if guard.mach is not None and it.umax > guard.mach * o.sound_speed:
        fluid = _fluid_rows(s)
        speed = np.linalg.norm(s.velocity[fluid], axis=1)
        over = speed > guard.mach * o.sound_speed
        rows = fluid[over][np.argsort(-speed[over], kind="stable")]
        raise _blow_up(sim, "speed", rows,
                       f"a fluid speed reached {it.umax:.3g} m/s, above guard.mach = {guard.mach:g} times the "
                       f"sound speed c0 = {o.sound_speed:.3g} m/s")


def _non_finite(s) -> np.ndarray:
    n = s.n_owned
    bad = ~np.isfinite(s.density[:n])
    for array in (s.position, s.velocity, s.acceleration):
        bad |= ~np.all(np.isfinite(array[:n]), axis=1)
    if s.polymer_stress is not None:
        bad |= ~np.all(np.isfinite(s.polymer_stress[:n].reshape(n, -1)), axis=1)
    return np.flatnonzero(bad & (s.kind[:n] == FLUID))


def outside_rows(s, grid) -> np.ndarray:
    n = s.n_owned
    x = s.position[:n]
    out = np.zeros(n, dtype=bool)
    for d in range(s.dim):
        if not grid.periodic[d]:
            out |= (x[:, d] < grid.lower[d]) | (x[:, d] >= grid.upper[d])
    return np.flatnonzero(out & (s.kind[:n] != RESERVE))


def _blow_up(sim, check: str, rows: np.ndarray, what: str) -> BlowUp:
    s = sim.state
    o = sim.options
    rows = np.asarray(rows, dtype=np.int64)
    named = []
    for i in rows[:NAMED]:
        where = s.position[i]
        at = f"at {_point(where)}" if np.all(np.isfinite(where)) else (
            f"at {_point(s.position_start[i])} when the step began" if sim.step_count > 0 else "at a non-finite place")
        speed = float(np.linalg.norm(s.velocity[i]))
        error = abs(float(s.density[i]) - o.rest_density) / o.rest_density
        named.append(f"id {int(s.id[i])} {at} (|u| {speed:.3g} m/s, density error {error:.3g})")
    count = len(rows)
    ids = [int(i) for i in s.id[rows]]
    comm = sim.system.comm
    # every rank raises the same error: the particles are named from all of them
    parts = comm.allgather((named, count, what if count else None, ids))
    named = [text for part in parts for text in part[0]][:NAMED]
    count = sum(part[1] for part in parts)
    ids = [i for part in parts for i in part[3]]
    what = next((part[2] for part in parts if part[2] is not None), what)
    what = what.replace("{count}", str(count))
    more = f" and {count - NAMED} more" if count > NAMED else ""
    particles = ("; ".join(named) + more) if named else "no single particle could be named"
    lines = [f"blow-up guard: {what} at step {sim.step_count}, t = {sim.time:.6g} s ({check}).",
             f"Particles: {particles}.",
             "Likely causes: " + _causes(sim, check)]
    error = BlowUp("\n".join(lines), check, sim.step_count, sim.time, ids)
    error.collective = True  # every rank raises it, with the same message
    return error


def viscous_solve_stop(sim, failed, dt: float) -> BlowUp:
    """The stop for an implicit viscous solve that missed its tolerance (every rank alike: the solver's
    numbers are reduced over them)."""
    o = sim.options
    lines = [f"blow-up guard: the implicit viscous solve of {failed.stage} did not converge at step "
             f"{sim.step_count + 1}, t = {sim.time:.6g} s, dt = {dt:.4g} s (viscous-solve): its residual is "
             f"{failed.residual:.3g} of the right-hand side after {failed.iterations} iterations, against "
             f"time.viscous_tolerance = {failed.tolerance:.3g}.",
             f"What to change: raise time.viscous_max_iterations (now {o.viscous_max_iterations}) or "
             "time.viscous_tolerance; if the residual is not finite or stalls, the state itself is failing (look "
             "at the crash snapshot), or the step is too long for the explicit part: lower time.acoustic_factor "
             "or set time.step."]
    error = BlowUp("\n".join(lines), "viscous-solve", sim.step_count, sim.time, [])
    error.collective = True
    return error


def _causes(sim, check: str) -> str:
    """The numbers that usually explain a blow-up: the step against its limits, Mach, Weissenberg."""
    o = sim.options
    it = sim.integrator
    limits = sim.limits_at_step_start or it.step_limits()
    tightest = min(limits, key=limits.get)
    ratio = sim.dt / limits[tightest] if sim.step_count > 0 else 0.0
    parts = []
    limit_text = ", ".join(f"{k} {v:.3g} s" for k, v in limits.items())
    if sim.step_count > 0:
        parts.append(f"the step dt = {sim.dt:.3g} s was {ratio:.2f} of the tightest limit ({tightest}; limits "
                     f"at the step's start: {limit_text})"
                     + ("; a fixed time.step near its limit leaves no margin, so let the step adapt"
                        if o.fixed_step is not None and ratio > 0.5 else ""))
    else:
        parts.append(f"the initial state already fails (limits: {limit_text})")
    umax = it.umax if math.isfinite(it.umax) else float("nan")
    mach = umax / o.sound_speed
    parts.append(f"Mach number max|u| / c0 = {mach:.3g} (c0 = {o.sound_speed:.3g} m/s; weak compressibility "
                 f"wants below 0.1, so raise equation_of_state.sound_speed if the flow is faster than the case "
                 f"expected)" if math.isfinite(mach) else
                 f"Mach number not measurable (non-finite speed; c0 = {o.sound_speed:.3g} m/s)")
    parts.append(f"largest density error {it.density_error:.3g}" if math.isfinite(it.density_error)
                 else "density error not measurable")
    if o.viscoelastic:
        wi = local_weissenberg(sim.state, o)
        fluid = sim.state.kind[: sim.state.n_owned] == FLUID
        finite = wi[fluid][np.isfinite(wi[fluid])]
        largest = float(sim.system.comm.max_values([finite.max() if finite.size else -1.0])[0])
        if largest >= 0:
            parts.append(f"largest local Weissenberg number lambda sqrt(2 D:D) = {largest:.3g} (above about "
                         f"10 an explicit stress update at this resolution is fragile: refine the spacing, shorten "
                         f"the step or add solvent viscosity)")
    hints = {
        "non-finite": "shorten the step (lower time.acoustic_factor or time.step) or look for particles "
                      "squeezed between walls in the crash snapshot",
        "conformation": "the flow is too elastic for this resolution and step: refine the spacing, shorten the "
                        "step or add solvent viscosity",
        "left-domain": "fluid escaped through an opening or a gap in a wall thinner than the kernel support, or "
                       "the region is smaller than the flow needs (set domain.min and domain.max to the box the "
                       "flow may reach); open the crash snapshot to see where",
        "density-error": "the sound speed is too low for the flow (raise equation_of_state.sound_speed), or "
                         "particles are compressed against a wall; raise guard.density_error if the case "
                         "really compresses this much",
        "speed": "the flow outran the sound speed: raise equation_of_state.sound_speed, or look for a "
                 "particle shot out of a jammed corner in the crash snapshot",
    }
    return "; ".join(parts) + ". What to try: " + hints[check] + "."
