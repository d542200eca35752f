"""What the ranks agree on once a step: the step's measures, the guard's and the run loop's flags, and the
neighbour-list rebuild plan.

One process (`LocalStepPlan`) has nothing to agree on: each evaluation tests its own list (the half-skin
test of csph.sph.neighbours) and the measures are its own. Under MPI (`MpiStepPlan`) a rebuild is a
collective act, so each evaluation asking the other ranks whether to rebuild would cost a reduction of
its own. Instead, one reduction at the end of each step carries the step's measures and what the next
step's plan needs (the largest displacement since the build, the box of all displacements, the largest
shift, whether an evaluation ran on a stale list); the next step's plan then bounds each particle's move
and decides, the same on every rank, whether the list is rebuilt during that step. An evaluation that
finds its list stale where the plan said it would not be is caught by that reduction and redone
(STALE_AT_END, STALE_WITHIN_STEP: the integrator's recovery).
"""

from __future__ import annotations

import math

import numpy as np

from csph.sph.shifting import largest_norm

# the stale-list flag of the step's reduction: the step's last evaluation ran on a stale list, or an
# earlier evaluation or the shift did (the reduction takes the larger)
STALE_AT_END = 1.0
STALE_WITHIN_STEP = 2.0


class LocalStepPlan:
    """One process: every evaluation decides its rebuild itself, no list goes stale, the measures and the
    flags are this process's own."""

    stale = False
    checks = ()  # the guard tests the state itself (csph.engine.guard)
    request_lag = 0  # a stop request acts at the step it was made in

    def before_step(self, dt: float, umax: float, amax: float) -> None:
        pass

    def after_step(self) -> None:
        pass

    def rebuild_now(self, neighbours, position, n_owned: int) -> bool:
        return neighbours.needs_rebuild(position, n_owned)

    def shifted(self, shift, kind, n: int) -> None:
        pass

    def forget(self) -> None:
        pass

    def stepped_rows(self, system) -> int:
        """The active rows: walls past them, which have no fluid neighbour, are left as they are."""
        return system.active_rows

    def agree(self, umax, amax, error, finite, local_checks, external_flags, stale_within_step, volume=None):
        """(umax, amax, density error, finite, stale flag, fluid volume) of the step: this process's own."""
        return umax, amax, error, finite, 0.0, volume

    def agreed_flags(self, local: list[float]) -> list[float]:
        """The run loop's flags (signals, the wall clock) as they are now."""
        return local


class MpiStepPlan:
    """The step's one reduction and the rebuild plan it feeds (module docstring)."""

    request_lag = 1  # a request travels in the next step's reduction

    def __init__(self, comm, system):
        self.comm = comm
        self.system = system
        # whether the neighbour list is rebuilt during a step is decided once, at the step's start, from the
        # previous step's reduction (plan_step); None: each evaluation decides with a reduction of its own
        self.planned_rebuild: bool | None = None
        self.stale = False  # an evaluation found the list stale where the plan said it would not be
        self.planned_box = None  # the displacement box the step's plan kept the list for, (low, high)
        self.local_shift = 0.0  # this rank's largest shift in the last step [m]
        # what the step's reduction carried: every rank's largest displacement since the list was built, the
        # box of all displacements, the largest shift, the guard's flags and the run loop's
        self.displacement = math.inf
        self.displacement_box = None
        self.largest_shift = 0.0
        self.checks = np.zeros(0)
        self.external = np.zeros(0)
        # a bound on the rounding of one step's displacement [m]: a few units in the last place of the
        # largest coordinate in the search region (positions are float64 in every precision)
        grid = system.grid
        extent = np.concatenate([np.abs(grid.lower), np.abs(grid.upper)])
        self.rounding_margin = 16.0 * np.finfo(np.float64).eps * float(np.max(extent[np.isfinite(extent)], initial=1.0))

    def before_step(self, dt: float, umax: float, amax: float) -> None:
        self.plan_step(dt, self.displacement, umax, amax, self.largest_shift, self.displacement_box)

    def plan_step(self, dt: float, displacement: float, umax: float, amax: float, shift: float, box=None):
        """Decide for the coming step of size dt whether its first evaluation rebuilds the neighbour
        list, from the largest displacement since the last build, speed, acceleration and shift of all
        ranks (the previous step's reduction), so that the step needs no reduction of its own.

        Within the step a particle moves at most reach = dt (max(umax, reserve and wall speeds) + dt amax / 2) before
        its shift: the midpoint is x0 + dt u0 / 2, the end x0 + dt u_mid with |u_mid| <= umax + dt amax / 2.
        The shift is taken as at most 1.5 times the last step's largest; should it exceed that, the final
        evaluation finds the list stale and the step's reduction has every rank rebuild and evaluate again.
        After a rebuild at the midpoint, the end (where the shift pass reads the list) lies within 1.5 reach
        of it; a step for which that exceeds half the skin decides at each evaluation instead."""
        system = self.system
        half_skin = 0.5 * system.neighbours.skin
        # the bound is tight where particles move at exactly the speed it counts (inlet reserves, and fluid
        # released from them before it has accelerated): the rounding of x0 + dt u and of the displacements
        # measured from the build then decides, so each step's reach carries that rounding as a margin
        reach = dt * (max(umax, system.reserve_speed, system.wall_speed) + 0.5 * dt * amax) + self.rounding_margin
        self.planned_box = None
        if not (math.isfinite(reach) and math.isfinite(displacement)) or 1.5 * reach > half_skin:
            self.planned_rebuild = None
        else:
            growth = reach + 1.5 * shift
            self.planned_rebuild = displacement + growth > half_skin
            if self.planned_rebuild and box is not None and np.all(np.isfinite(box)):
                # the list also holds while the box of all displacements has a diagonal no longer than the
                # skin (|d_i - d_j| is at most that diagonal): a flow moving one way keeps it twice as long
                dim = system.state.dim
                low, high = box[:dim] - growth, box[dim:] + growth
                if float(np.sum((high - low) ** 2)) <= system.neighbours.skin ** 2:
                    self.planned_rebuild = False
                    self.planned_box = (low, high)  # each rank checks its rows stayed inside it
        self.stale = False

    def after_step(self) -> None:
        self.planned_rebuild = None  # evaluations outside a step decide for themselves

    def rebuild_now(self, neighbours, position, n_owned: int) -> bool:
        """Whether this evaluation rebuilds the list: the same answer on every rank."""
        if self.planned_rebuild is None:
            return self.comm.any(neighbours.needs_rebuild(position, n_owned))
        # the same on every rank: the plan is, and so is a list dropped by an inflow release or a restart
        rebuild = self.planned_rebuild or neighbours.reference_position is None
        self.planned_rebuild = False  # at most once in the step
        if rebuild:
            self.planned_box = None  # a fresh list: the half-skin test applies from it
        elif self.planned_box is not None:
            self.stale |= not neighbours.within_box(position, *self.planned_box)
        else:
            self.stale |= neighbours.needs_rebuild(position, n_owned)
        return rebuild

    def shifted(self, shift, kind, n: int) -> None:
        self.local_shift = largest_norm(shift, kind, n)

    def forget(self) -> None:
        """After a stale list: no plan, each evaluation decides with a reduction of its own."""
        self.stale = False
        self.planned_rebuild = None

    def stepped_rows(self, system) -> int:
        """Every owned row: the recovery from a stale list (the integrator's) restores rows from their
        start-of-step copies after migration, which must then hold every row's."""
        return system.state.n_owned

    def agree(self, umax, amax, error, finite, local_checks, external_flags, stale_within_step, volume=None):
        """One reduction gives every rank the same step size, the same guard verdicts and the same stop
        requests (NaN compares false, so a non-finite value travels as its own flag), and the next step's
        plan. Returns (umax, amax, density error, finite, stale flag, fluid volume), the measures NaN where
        some rank's state is not finite. `volume`, this rank's fluid volume in whole units where the case
        holds it (else None), rides in two slots of its own per rank (its high and low 26 bits, each exact
        in a double; zero in the other ranks' slots, so MAX hands every rank every rank's), and the integer
        total is the same on every rank, and for any number of ranks, without a second reduction."""
        checks = list(local_checks()) if local_checks is not None else []
        external = list(external_flags()) if external_flags is not None else []
        system = self.system
        s = system.state
        # the displacement is inf where the list has no rows for these particles: MAX passes it on
        # and the box of all displacements (its lows negated, so that MAX reduces both ends)
        largest, box = system.neighbours.displacement_extent(s.position)
        dim = s.dim
        # 2: an evaluation or the shift before the step's last evaluation ran on a stale list (the step is
        # wrong); 1: only the last evaluation did (its rates are)
        stale = STALE_WITHIN_STEP if stale_within_step else (STALE_AT_END if self.stale else 0.0)
        plan = [largest, stale, self.local_shift] + list(-box[:dim]) + list(box[dim:])
        volumes = []
        if volume is not None:
            volumes = [0.0] * (2 * self.comm.size)
            volumes[2 * self.comm.rank: 2 * self.comm.rank + 2] = [float(volume >> 26), float(volume & (2**26 - 1))]
        reduced = self.comm.max_values([umax if finite else 0.0, amax if finite else 0.0, error if finite else 0.0,
                                        0.0 if finite else 1.0] + plan + checks + volumes + external)
        umax, amax, error, bad = reduced[:4]
        self.displacement, stale, self.largest_shift = reduced[4:7]
        end = 7 + 2 * dim
        self.displacement_box = np.concatenate([-reduced[7: 7 + dim], reduced[7 + dim: end]])
        self.checks = reduced[end: end + len(checks)]
        end += len(checks)
        if volume is not None:
            slots = reduced[end: end + len(volumes)]
            volume = sum((int(high) << 26) + int(low) for high, low in zip(slots[0::2], slots[1::2]))
            end += len(volumes)
        self.external = reduced[end:]
        finite = bad == 0.0
        if not finite:
            umax = amax = error = float("nan")
        return umax, amax, error, finite, stale, volume

    def agreed_flags(self, local: list[float]) -> list[float]:
        """The run loop's flags as the step's reduction carried them (every rank's largest), so that a
        signal to any rank, or rank 0's clock, acts on every rank at the same step; a request that came
        after the reduction is carried by the next one."""
        return self.external
