"""Time integration. The paper's printed pair (32)-(33), a half-step predictor followed by
X^n + dt/2 (Gamma^n + Gamma~), is only first order and is not used.

`predictor_corrector` (the default): the second-order midpoint predictor-corrector of Monaghan (1989),
X^{n+1/2} = X^n + dt/2 Gamma(X^n);  X^{n+1} = X^n + dt Gamma(X^{n+1/2}),
which equals X~ = X^n + dt/2 Gamma(X^{n+1/2}), X^{n+1} = 2 X~ - X^n. Two evaluations a step: at the
midpoint and at the end, whose rates start the next step.

`extrapolated_midpoint`: the same midpoint step with one evaluation. The predictor takes Gamma(X^n)
extrapolated linearly in time from the last two midpoint evaluations, Gamma^{n-1/2} and Gamma^{n-3/2}.
That estimate is off by O(dt^2), so the midpoint is off by O(dt^3) and the step stays second order. Its
linear stability region is smaller: for y' = lambda y it is stable on the negative real axis only for
dt |lambda| <= 2/3 (the predictor-corrector: 2), so the limits set by damped modes (viscosity, polymer
relaxation) shrink to a third (csph.case.derived.damped_limit_scale); on the imaginary axis, where the
predictor-corrector grows slowly at any step, it damps up to dt |lambda| = 0.77. Where the acoustic
limit sets the step (most flows above Re ~ 10), a step costs about half as much; where viscosity does, a
unit of simulated time costs about 1.5 times as much.
"""

from __future__ import annotations

import functools
import math

import numba as nb
import numpy as np

from csph.case.derived import acoustic_limit, force_limit
from csph.parallel.step_plan import STALE_WITHIN_STEP
from csph.sph.kinds import FLUID, RESERVE, WALL
from csph.sph.polymer import polymer_stress_from_log
from csph.sph.viscous_operator import combine, combine3, copy_rows, largest_change


@nb.njit(cache=True, parallel=True)
def save_start(position, velocity, density, position_start, velocity_start, density_start, n):
    dim = position.shape[1]
    for i in nb.prange(n):
        for d in range(dim):
            position_start[i, d] = position[i, d]
            velocity_start[i, d] = velocity[i, d]
        density_start[i] = density[i]


@nb.njit(cache=True, inline="always")
def advance_row(position, velocity, density, position_start, velocity_start, density_start, acceleration,
                density_rate, kind, i, dt, lower, box_length, periodic, moving_walls) -> bool:
    """Row i of `advance`; whether it is a fluid row."""
    dim = position.shape[1]
    k = kind[i]
    if k == RESERVE:
        for d in range(dim):
            position[i, d] = position_start[i, d] + dt * velocity[i, d]
        return False
    if moving_walls and k == WALL:
        for d in range(dim):
            x = position_start[i, d] + dt * velocity[i, d]
            if periodic[d]:
                x = lower[d] + (x - lower[d]) % box_length[d]
            position[i, d] = x
        return False
    if k != FLUID:
        return False
    for d in range(dim):
        x = position_start[i, d] + dt * velocity[i, d]
        if periodic[d]:
            x = lower[d] + (x - lower[d]) % box_length[d]
        position[i, d] = x
        velocity[i, d] = velocity_start[i, d] + dt * acceleration[i, d]
    density[i] = density_start[i] + dt * density_rate[i]
    return True


@nb.njit(cache=True, parallel=True)
def advance(position, velocity, density, position_start, velocity_start, density_start,
            acceleration, density_rate, kind, n, dt, lower, box_length, periodic, moving_walls):
    """x = x0 + dt u, u = u0 + dt a, rho = rho0 + dt drho/dt for fluid particles, u the current velocity;
    inlet reserves move at their prescribed velocity; walls stay, or with `moving_walls` move at theirs
    (zero for the walls that rest)."""
    for i in nb.prange(n):
        advance_row(position, velocity, density, position_start, velocity_start, density_start, acceleration,
                    density_rate, kind, i, dt, lower, box_length, periodic, moving_walls)


@nb.njit(cache=True, parallel=True)
def save_polymer_start(polymer_stress, polymer_stress_start, n):
    modes = polymer_stress.shape[1]
    comps = polymer_stress.shape[2]
    for i in nb.prange(n):
        for m in range(modes):
            for c in range(comps):
                polymer_stress_start[i, m, c] = polymer_stress[i, m, c]


@nb.njit(cache=True, parallel=True)
def advance_polymer(polymer_stress, polymer_stress_start, polymer_stress_rate, kind, n, dt):
    """tau = tau0 + dt dtau/dt for fluid particles (wall particles take theirs from the fluid, eq. 35)."""
    modes = polymer_stress.shape[1]
    comps = polymer_stress.shape[2]
    for i in nb.prange(n):
        if kind[i] != FLUID:
            continue
        for m in range(modes):
            for c in range(comps):
                polymer_stress[i, m, c] = polymer_stress_start[i, m, c] + dt * polymer_stress_rate[i, m, c]


@nb.njit(cache=True, parallel=True)
def extrapolate_rates(rate, rate_previous, n, ratio):
    """rate <- rate + ratio (rate - rate_previous) and rate_previous <- the old rate, rows 0..n-1 of an
    array of any trailing shape: the predictor's estimate of the rates at the step's start, and the
    history the next step extrapolates from."""
    flat = rate.reshape(rate.shape[0], -1)
    flat_previous = rate_previous.reshape(rate.shape[0], -1)
    width = flat.shape[1]
    for i in nb.prange(n):
        for c in range(width):
            current = flat[i, c]
            flat[i, c] = current + ratio * (current - flat_previous[i, c])
            flat_previous[i, c] = current


@nb.njit(cache=True, inline="always")
def open_chunk(partial, c):
    """Start chunk c's maxima (|u|^2, |a|^2, density error, all finite)."""
    partial[c, 0] = 0.0
    partial[c, 1] = 0.0
    partial[c, 2] = 0.0
    partial[c, 3] = 1.0


@nb.njit(cache=True, inline="always")
def fold_fluid_row(partial, c, velocity, acceleration, density, i, rest_density):
    """Fold fluid row i into chunk c's maxima."""
    su = 0.0
    sa = 0.0
    for d in range(velocity.shape[1]):
        su += velocity[i, d] * velocity[i, d]
        sa += acceleration[i, d] * acceleration[i, d]
    e = abs(density[i] - rest_density) / rest_density
    if not (np.isfinite(su) and np.isfinite(sa) and np.isfinite(e)):
        partial[c, 3] = 0.0
    partial[c, 0] = max(partial[c, 0], su)
    partial[c, 1] = max(partial[c, 1], sa)
    partial[c, 2] = max(partial[c, 2], e)


@nb.njit(cache=True, parallel=True)
def advance_with_extremes(position, velocity, density, position_start, velocity_start, density_start,
                          acceleration, density_rate, kind, n, dt, lower, box_length, periodic, moving_walls,
                          rest_density, partial):
    """`advance`, and in the same pass fluid_extremes' chunk maxima of the advanced state into `partial`
    (the extrapolated midpoint's step ends with this advance and no evaluation, so its measures can be
    taken here; `reduce_extremes` finishes them)."""
    chunks = partial.shape[0]
    for c in nb.prange(chunks):
        open_chunk(partial, c)
        for i in range(c * n // chunks, (c + 1) * n // chunks):
            if advance_row(position, velocity, density, position_start, velocity_start, density_start,
                           acceleration, density_rate, kind, i, dt, lower, box_length, periodic, moving_walls):
                # as stored: a float32 run's velocity is rounded
                fold_fluid_row(partial, c, velocity, acceleration, density, i, rest_density)


@nb.njit(cache=True, parallel=True)
def predict_extrapolated(position, velocity, density, position_start, velocity_start, density_start,
                         acceleration, density_rate, acceleration_previous, density_rate_previous, kind, n,
                         half_dt, ratio, lower, box_length, periodic, moving_walls):
    """The extrapolated midpoint's predictor in one pass over the particles: save_start, extrapolate_rates
    of the acceleration and the density rate, and advance by half_dt with the extrapolated rates (the
    three kernels one after the other give the same numbers; this reads and writes each row once)."""
    dim = position.shape[1]
    for i in nb.prange(n):
        for d in range(dim):
            position_start[i, d] = position[i, d]
            velocity_start[i, d] = velocity[i, d]
            current = acceleration[i, d]
            acceleration[i, d] = current + ratio * (current - acceleration_previous[i, d])
            acceleration_previous[i, d] = current
        density_start[i] = density[i]
        current = density_rate[i]
        density_rate[i] = current + ratio * (current - density_rate_previous[i])
        density_rate_previous[i] = current
        advance_row(position, velocity, density, position_start, velocity_start, density_start, acceleration,
                    density_rate, kind, i, half_dt, lower, box_length, periodic, moving_walls)


@nb.njit(cache=True, parallel=True)
def fluid_extremes(velocity, acceleration, density, kind, n, rest_density, partial):
    """(max |u|, max |a|, max |rho - rho0| / rho0, all finite) over fluid particles.

    The rows are cut into as many contiguous chunks as `partial` has rows (a work array the integrator
    allocates once, a cache line per chunk), each chunk's maxima found in parallel, then reduced: maxima
    do not depend on the order, so the result is the serial one."""
    chunks = partial.shape[0]
    for c in nb.prange(chunks):
        open_chunk(partial, c)
        for i in range(c * n // chunks, (c + 1) * n // chunks):
            if kind[i] == FLUID:
                fold_fluid_row(partial, c, velocity, acceleration, density, i, rest_density)
    return reduce_extremes(partial)


@nb.njit(cache=True)
def reduce_extremes(partial):
    """(max |u|, max |a|, max density error, all finite) from the chunk maxima of fluid_extremes or
    advance_with_extremes."""
    u2max = 0.0
    a2max = 0.0
    emax = 0.0
    finite = True
    for c in range(partial.shape[0]):
        u2max = max(u2max, partial[c, 0])
        a2max = max(a2max, partial[c, 1])
        emax = max(emax, partial[c, 2])
        finite = finite and partial[c, 3] == 1.0
    return math.sqrt(u2max), math.sqrt(a2max), emax, finite


# the fluid volume is summed as whole units of 2^-30 d0^dim per particle: integer sums do not depend on their
# order, so that 1, 2 or 3 ranks (and any thread count) hold the same volume to the last bit; the rounding,
# at most 5e-10 of the fluid's volume, is far below the creep the hold removes
VOLUME_UNITS_PER_CELL = 2**30


@nb.njit(cache=True)
def fluid_volume_units(mass, density, kind, n, cell_volume):
    """The sum of m / rho over the fluid rows below n, in units of cell_volume / VOLUME_UNITS_PER_CELL, each
    row's rounded to a whole unit (cell_volume: d0^dim)."""
    unit = cell_volume / VOLUME_UNITS_PER_CELL
    total = 0
    for i in range(n):
        if kind[i] == FLUID:
            total += np.int64(round(mass[i] / density[i] / unit))
    return total


@nb.njit(cache=True, parallel=True)
def scale_fluid_density(density, kind, n, factor):
    """Every fluid density below row n times `factor`."""
    for i in nb.prange(n):
        if kind[i] == FLUID:
            density[i] *= factor


class PredictorCorrector:
    """Advances a System by one step; the step size is chosen from the rates at the start."""

    def __init__(self, system):
        self.system = system
        self.lower = system.grid.lower
        self.umax = 0.0
        self.amax = 0.0
        self.density_error = 0.0
        self.finite = True
        # under MPI the guard's local checks and the run loop's flags (signals, the wall clock) ride on
        # the step's one reduction (csph.parallel.step_plan): `local_checks` and `external_flags` give this
        # rank's values
        self.local_checks = None
        self.external_flags = None
        # fluid_extremes' chunk maxima, 8 columns so that each chunk has a cache line of its own
        self._extremes_work = np.zeros((4 * nb.get_num_threads(), 8))
        self._extremes_taken = False  # whether _extremes_work holds the present state's
        self._step_size: float | None = None  # the step being taken, for a redo (_recover_stale)
        self._stale_within_step = False  # (MPI) a list went stale before the step's last evaluation
        # with implicit viscosity: the last step's largest velocity change over dt [m/s^2], the acceleration
        # the force limit and the rebuild plan see (the explicit rates alone miss the viscous part)
        self._implicit_acceleration: float | None = None
        # scheme.fluid_volume held: the fluid's volume sum m / rho (fluid_volume_units). In a confined flow it
        # is constant, but the continuity equation's kernel sums over sheared, disordered particles do not add
        # up to zero, and the mean density would creep, and with it the background pressure, whose force on a
        # disordered arrangement then shifts the flow. The first measure (below) takes it, on the step's
        # reduction; each measure after a step sets the factor that the next step's end densities take
        # before anything reads them (_hold_volume), so that the start-of-step copies stay as the last
        # evaluation saw them and a step taken again (MPI) is the same step
        self.held_volume: int | None = None
        self.volume_factor = 1.0
        system.evaluate()
        self._measure()

    def _measure(self):
        s = self.system.state
        o = self.system.options
        if self._extremes_taken:
            # the step's last pass took them (advance_with_extremes)
            umax, amax, error, finite = reduce_extremes(self._extremes_work)
            self._extremes_taken = False
        else:
            umax, amax, error, finite = fluid_extremes(s.velocity, s.acceleration, s.density, s.kind,
                                                       self.system.stepped_rows,
                                                       o.rest_density, self._extremes_work)
        if self._implicit_acceleration is not None:
            amax = self._implicit_acceleration
        volume = None
        if o.hold_fluid_volume:
            volume = int(fluid_volume_units(s.mass, s.density, s.kind, s.n_owned, o.spacing**s.dim))
        # every rank's measures (one process: its own), and whether some rank's list went stale
        umax, amax, error, finite, stale, volume = self.system.step_plan.agree(
            umax, amax, error, finite, self.local_checks, self.external_flags, self._stale_within_step, volume)
        self._stale_within_step = False
        if stale:
            self._recover_stale(stale == STALE_WITHIN_STEP)
            return
        self.umax, self.amax, self.density_error, self.finite = umax, amax, error, finite
        if volume is not None and finite:
            if self.held_volume is None:
                self.held_volume = volume  # the initial state's
            # one factor for all (a ratio of integers, rounded once): sum m / (factor rho) is the held volume
            self.volume_factor = volume / self.held_volume

    def state_dict(self) -> dict:
        """What a restart needs of the integrator: the measures of the state's rates (scalars)."""
        out = {"umax": self.umax, "amax": self.amax, "density_error": self.density_error, "finite": bool(self.finite)}
        if self._implicit_acceleration is not None:
            out["implicit_acceleration"] = self._implicit_acceleration
        if self.held_volume is not None:
            out["held_fluid_volume"] = self.held_volume
            out["volume_factor"] = self.volume_factor
        return out

    def load_state(self, state: dict) -> bool:
        """Take the measures of a state_dict (this integrator's or another's); whether the state's rates must
        be evaluated afresh: those of the extrapolated midpoint's state (it carries `rate_age`) are a
        midpoint's, not the present state's."""
        self.umax, self.amax = state["umax"], state["amax"]
        self.density_error, self.finite = state["density_error"], state["finite"]
        if self.system.viscous_solver is not None:
            self._implicit_acceleration = state.get("implicit_acceleration")
        if self.held_volume is not None and "held_fluid_volume" in state:
            self.held_volume = state["held_fluid_volume"]
            self.volume_factor = state["volume_factor"]
        return "rate_age" in state

    def _recover_stale(self, within_step: bool):
        """(MPI) Some rank's evaluation ran on a list the plan wrongly kept. Where that was the step's last
        evaluation (the shift's reach is only estimated), every rank rebuilds and evaluates again. Where it
        was an earlier one, or the shift's, the step itself is wrong: every rank takes the state back to the
        step's start, rebuilds, evaluates there and takes the step again, each evaluation deciding its rebuild
        with a reduction of its own. Then all measure afresh."""
        sys = self.system
        sys.step_plan.forget()
        sys.neighbours.reference_position = None
        if within_step and self._step_size is not None:
            self._restore_start()
            sys.evaluate()
            self._restart_history()
            self._take_step(self._step_size)
        else:
            sys.evaluate()
        self._measure()

    def _restore_start(self):
        """The state back at the step's start, from the start-of-step copies (every owned row: under MPI the
        integrator steps them all, stepped_rows)."""
        sys = self.system
        s = sys.state
        n = s.n_owned
        save_start(s.position_start, s.velocity_start, s.density_start, s.position, s.velocity, s.density, n)
        if sys.options.viscoelastic:
            current, start = self._polymer_pair()
            current[:n] = start[:n]
            if sys.options.log_conformation:
                polymer_stress_from_log(s.log_conformation, sys.options.mode_parameters, s.kind, n, s.polymer_stress)

    def _hold_volume(self):
        """With the fluid volume held: the step's end densities times the factor the last measure set (one step
        behind: the measure rides on the step's reduction, after the step)."""
        if self.volume_factor != 1.0:
            s = self.system.state
            scale_fluid_density(s.density, s.kind, s.n_owned, self.volume_factor)

    def _restart_history(self):
        """After the rates were evaluated afresh outside the step's sequence: what the integrator carries
        from step to step restarts from them (the predictor-corrector carries nothing)."""

    def step_limits(self) -> dict[str, float]:
        """Current stability limits: acoustic (with the flow speed), viscous, force, and the polymer's relaxation
        and elastic ones (csph.case.derived)."""
        o = self.system.options
        limits = {
            "acoustic": acoustic_limit(o.acoustic_factor, o.h, o.sound_speed, max(self.umax, self.system.wall_speed)),
        }
        if self.system.viscous_solver is None:
            limits["viscous"] = o.viscous_limit
        if self.amax > 0:
            limits["force"] = force_limit(o.force_factor, o.h, self.amax)
        if o.relaxation_limit is not None:
            limits["relaxation"] = o.relaxation_limit
        if o.elastic_limit is not None:
            limits["elastic"] = o.elastic_limit
        return limits

    def stable_step(self, limits: dict[str, float] | None = None) -> float:
        """The fixed step, or the tightest of `limits` (default: the current step_limits())."""
        o = self.system.options
        if o.fixed_step is not None:
            return o.fixed_step
        return min((limits or self.step_limits()).values())

    def _polymer_pair(self):
        """What the constitutive update advances and its start-of-step copy: the polymer stress, or its
        log-conformation (csph.physics.log_conformation)."""
        s = self.system.state
        if self.system.options.log_conformation:
            return s.log_conformation, s.log_conformation_start
        return s.polymer_stress, s.polymer_stress_start

    def _advance_polymer(self, n: int, dt: float):
        s = self.system.state
        o = self.system.options
        advance_polymer(*self._polymer_pair(), s.polymer_stress_rate, s.kind, n, dt)
        if o.log_conformation:
            polymer_stress_from_log(s.log_conformation, o.mode_parameters, s.kind, n, s.polymer_stress)

    def step(self, dt: float):
        """One step of size dt from the state whose rates were evaluated last."""
        plan = self.system.step_plan
        plan.before_step(dt, self.umax, self._planned_acceleration())
        self._step_size = dt
        self._take_step(dt)
        self._measure()
        self._step_size = None
        plan.after_step()

    def _planned_acceleration(self) -> float:
        """(MPI) The largest acceleration the step's rebuild plan counts with: the measured one."""
        return self.amax

    def _implicit_midpoint(self, dt: float):
        """The implicit-explicit step's midpoint stage (time.viscosity: implicit), run by the midpoint's
        evaluation once its neighbours and wall values are the midpoint's: with A the solvent operator there
        (csph.engine.viscous_solve), the predicted velocity u* = u^n + dt/2 a_E^n becomes U2, the solution of
        U2 - dt/4 A U2 = u* + dt/4 A u^n (guess u^n)."""
        sys = self.system
        s = sys.state
        solver = sys.viscous_solver
        solver.prepare()
        start_operator = solver.vector("start_operator")
        solver.apply_affine(s.velocity_start, start_operator)
        rhs = solver.vector("rhs")
        combine(rhs, s.velocity, 0.25 * dt, start_operator, solver.rows)
        midpoint = solver.vector("midpoint")
        copy_rows(midpoint, s.velocity_start, solver.rows)
        solver.solve(0.25 * dt, rhs, midpoint, start_operator, "the midpoint stage")
        solver.solution_operator(0.25 * dt, rhs, midpoint, solver.vector("midpoint_operator"))
        copy_rows(s.velocity, midpoint, solver.rows)
        sys.refresh_wall_values()

    def _implicit_end(self, dt: float):
        """The implicit-explicit step's last stage, at the midpoint's operator: U3 solves
        U3 - dt/3 A U3 = u^n + dt a_E(midpoint) + dt/3 (A u^n + A U2), from the guess 2 U2 - u^n (whose A is
        2 A U2 - A u^n); left in the solver's "end" vector."""
        sys = self.system
        s = sys.state
        solver = sys.viscous_solver
        start_operator = solver.vector("start_operator")
        midpoint_operator = solver.vector("midpoint_operator")
        rhs = solver.vector("rhs")
        combine3(rhs, s.velocity_start, dt, s.acceleration, dt / 3.0, start_operator, solver.rows)
        combine(rhs, rhs, dt / 3.0, midpoint_operator, solver.rows)
        end = solver.vector("end")
        midpoint = solver.vector("midpoint")
        combine3(end, midpoint, 1.0, midpoint, -1.0, s.velocity_start, solver.rows)
        guess_operator = solver.vector("guess_operator")
        combine3(guess_operator, midpoint_operator, 1.0, midpoint_operator, -1.0, start_operator, solver.rows)
        solver.solve(dt / 3.0, rhs, end, guess_operator, "the end of the step")
        return end

    def _finish_implicit(self, dt: float, end):
        """The fluid's velocity becomes U3 (the advance has moved the particles with U2); the step's largest
        velocity change over dt is the acceleration the next step's limits see."""
        s = self.system.state
        rows = self.system.viscous_solver.rows
        copy_rows(s.velocity, end, rows)
        self._implicit_acceleration = math.sqrt(largest_change(s.velocity, s.velocity_start, rows)) / dt

    def _take_step(self, dt: float):
        """The midpoint step with two evaluations, and the shift before the second. With implicit viscosity
        the velocity's stages are the implicit-explicit ones (csph.case.modal.implicit_step_matrix): the
        solves at the midpoint, the rest as without."""
        sys = self.system
        s = sys.state
        # walls far from the fluid stay as they are: the rows past the active ones are such walls, whose
        # start-of-step copies are then not taken (advance leaves resting walls alone)
        n = sys.stepped_rows
        g = sys.grid
        polymer = sys.options.viscoelastic
        save_start(s.position, s.velocity, s.density, s.position_start, s.velocity_start, s.density_start, n)
        if polymer:
            save_polymer_start(*self._polymer_pair(), n)
        advance(s.position, s.velocity, s.density, s.position_start, s.velocity_start, s.density_start,
                s.acceleration, s.density_rate, s.kind, n, 0.5 * dt, self.lower, g.box_length, g.periodic,
                sys.walls_move)
        if polymer:
            self._advance_polymer(n, 0.5 * dt)
        implicit = sys.viscous_solver is not None
        sys.evaluate(functools.partial(self._implicit_midpoint, dt) if implicit else None)
        n = sys.stepped_rows  # the evaluation's rebuild may have moved particles (with their start values)
        end = self._implicit_end(dt) if implicit else None
        advance(s.position, s.velocity, s.density, s.position_start, s.velocity_start, s.density_start,
                s.acceleration, s.density_rate, s.kind, n, dt, self.lower, g.box_length, g.periodic, sys.walls_move)
        self._hold_volume()
        if implicit:
            self._finish_implicit(dt, end)
        if polymer:
            self._advance_polymer(n, dt)
        if sys.shifting:
            sys.shift_particles(dt, self.umax)
        # (MPI) a stale list so far (the midpoint's, or the shift's) makes the step's reduction redo the step
        self._stale_within_step = sys.step_plan.stale
        sys.evaluate()


class ExtrapolatedMidpoint(PredictorCorrector):
    """The midpoint step with one evaluation (module docstring): the predictor extrapolates the rates of
    the last two midpoint evaluations to the step's start.

    `rate_age` is how long before now the rates in the state were evaluated, `history_age` the same for
    the rates before them (None: no history, and the rates are taken as they are, exact at the first
    step, where they were evaluated now)."""

    def __init__(self, system):
        system.state.enable_rate_history()
        self.rate_age = 0.0
        self.history_age: float | None = None
        self.previous_amax = 0.0
        super().__init__(system)

    def state_dict(self) -> dict:
        """The measures, and the history: how old the rates in the state are."""
        return {**super().state_dict(), "rate_age": self.rate_age, "history_age": self.history_age,
                "previous_amax": self.previous_amax}

    def load_state(self, state: dict) -> bool:
        """The rates in the state are taken as they are: with their history, or from the predictor-corrector
        (no `rate_age`), whose rates are the present state's, exact for a first step."""
        super().load_state(state)
        if "rate_age" in state:
            self.rate_age, self.history_age = state["rate_age"], state["history_age"]
            self.previous_amax = state["previous_amax"]
        else:
            self.rate_age, self.history_age = 0.0, None
            self.previous_amax = self.amax
        return False

    def extrapolation_ratio(self) -> float:
        """How far past the last midpoint the rates are extrapolated, in units of the spacing between the
        last two: at most 1 (steps of any sizes)."""
        if self.history_age is None:
            return 0.0
        return self.rate_age / (self.history_age - self.rate_age)

    def _restart_history(self):
        """The rates in the state were just evaluated: exact, with no history to extrapolate from."""
        self.rate_age, self.history_age = 0.0, None

    def _recover_stale(self, within_step: bool):
        """(MPI) As the predictor-corrector's; the step's one evaluation is its midpoint, so a stale list in a
        step always redoes the step. A redone step starts from exact rates at its start, with no history."""
        super()._recover_stale(True)
        if self._step_size is None:
            self._restart_history()

    def _planned_acceleration(self) -> float:
        """The extrapolated acceleration is at most 1 + 2 ratio <= 3 times the largest of the last two."""
        return 3.0 * max(self.amax, self.previous_amax)

    def _take_step(self, dt: float):
        """The step with one evaluation, at the midpoint."""
        sys = self.system
        s = sys.state
        n = sys.stepped_rows  # as in the predictor-corrector's step
        g = sys.grid
        polymer = sys.options.viscoelastic
        ratio = self.extrapolation_ratio()
        predict_extrapolated(s.position, s.velocity, s.density, s.position_start, s.velocity_start, s.density_start,
                             s.acceleration, s.density_rate, s.acceleration_previous, s.density_rate_previous,
                             s.kind, n, 0.5 * dt, ratio, self.lower, g.box_length, g.periodic, sys.walls_move)
        if polymer:
            save_polymer_start(*self._polymer_pair(), n)
            extrapolate_rates(s.polymer_stress_rate, s.polymer_stress_rate_previous, n, ratio)
            self._advance_polymer(n, 0.5 * dt)
        implicit = sys.viscous_solver is not None
        sys.evaluate(functools.partial(self._implicit_midpoint, dt) if implicit else None)
        n = sys.stepped_rows  # the evaluation's rebuild may have moved particles (with their history)
        if implicit:
            # the velocity the advance gives is replaced by the last stage's solution: the extremes are
            # measured after it (_measure)
            end = self._implicit_end(dt)
            advance(s.position, s.velocity, s.density, s.position_start, s.velocity_start, s.density_start,
                    s.acceleration, s.density_rate, s.kind, n, dt, self.lower, g.box_length, g.periodic,
                    sys.walls_move)
            self._finish_implicit(dt, end)
        else:
            advance_with_extremes(s.position, s.velocity, s.density, s.position_start, s.velocity_start,
                                  s.density_start, s.acceleration, s.density_rate, s.kind, n, dt, self.lower,
                                  g.box_length, g.periodic, sys.walls_move, sys.options.rest_density,
                                  self._extremes_work)
            # the shift below moves positions (and with correct_fields nudges velocity and density by delta_r .
            # grad phi, under a tenth of a spacing's change of them), and a held volume scales the densities by
            # a step's creep, a few 1e-5 at most: the extremes stand
            self._extremes_taken = True
        self._hold_volume()
        if polymer:
            self._advance_polymer(n, dt)
        self.history_age = self.rate_age + dt
        self.rate_age = 0.5 * dt
        if sys.shifting:
            sys.shift_particles(dt, self.umax)
        self._stale_within_step = sys.step_plan.stale  # (MPI) the step's reduction then redoes the step
        self.previous_amax = self.amax
