"""A simulation of one case: scene, state, rates and time stepping, without any files."""

from __future__ import annotations

import numpy as np

from csph.case.derived import counts_by_kind
from csph.case.schema import Case
from csph.engine.inflow import Inflow
from csph.engine.integrator import ExtrapolatedMidpoint, PredictorCorrector
from csph.engine.options import options_from_case
from csph.engine.state import ParticleState
from csph.engine.system import System
from csph.engine.viscous_solve import ViscousSolveFailed
from csph.engine.wall_motion import WallMotions
from csph.engine.guard import check_state, local_checks, viscous_solve_stop
from csph.errors import CaseError
from csph.parallel.serial import SerialCommunicator
from csph.sph.kinds import FLUID
from csph.sph.correction import GRADIENT_TSPH


class Simulation:
    def __init__(self, case: Case, scene=None, comm=None):
        """`comm`: an MpiCommunicator to run as one of several ranks (csph.parallel.mpi); default serial."""
        self.case = case
        self.options = options_from_case(case)
        comm = comm if comm is not None else SerialCommunicator()
        # each rank builds its own share of the scene; a scene given whole is cut by rank 0
        self.scene = comm.build_share(case) if scene is None else comm.distribute_scene(lambda: scene)
        sc = self.scene
        ids, total = sc.ids, sc.global_count  # global ids: the index in the whole scene's order
        self.state = ParticleState(sc.position, sc.velocity, sc.density, sc.mass,
                                   sc.kind, ids, real=np.float32 if self.options.float32 else np.float64)
        self.inflow = None
        if sc.inlet is not None:
            self.state.enable_inlets(sc.inlet)
            self.inflow = Inflow(case, sc.inlet_geometries, comm=comm)
            self.inflow.next_id = total  # ids are global: the next after the whole scene's
        if sc.mirror_offset is not None:
            self.state.enable_mirror_walls(sc.mirror_offset, sc.free_slip)
        self.wall_motions = None
        if sc.wall_motion is not None:
            self.state.enable_wall_motion(sc.wall_motion)
            self.wall_motions = WallMotions(sc.motions)
        self.last_conformation = (-1, -1, 0.0)
        try:
            self.system = System(self.options, self.state, sc.lower, sc.upper, sc.periodic, comm=comm)
        except ValueError as e:
            raise CaseError([f"domain.periodic: {e}."]) from None
        if self.wall_motions is not None:
            self.system.wall_speed = self.wall_motions.largest_speed(0.0)
        integrator = ExtrapolatedMidpoint if self.options.integrator == "extrapolated_midpoint" else PredictorCorrector
        self.integrator = integrator(self.system)
        # (MPI) from the first step on, the guard's local flags travel in the step's reduction
        self.integrator.local_checks = lambda: local_checks(self)
        self.integrator._measure()
        self._check_gradient_branches()
        self.time = 0.0
        self.step_count = 0
        # the limits the last step was chosen against, for the blow-up guard's diagnosis
        self.limits_at_step_start: dict[str, float] | None = None
        self.dt = self.integrator.stable_step()
        self._check()

    def _check_gradient_branches(self):
        """A corrected scheme whose criterion leaves no fluid particle interior would run plain SPH
        under another name: refuse it."""
        o = self.options
        s = self.state
        if o.gradient_mode == GRADIENT_TSPH:
            return
        fluid = s.kind[: s.n_owned] == FLUID
        comm = self.system.comm
        if comm.any(fluid.any()) and not comm.any(np.any(s.corrected[: s.n_owned] & fluid)):
            c = self.case.scheme
            raise CaseError([
                f"scheme.csph: with scheme.gradient = {c.gradient} no fluid particle passes the interior criterion "
                f"at the start (completeness {c.csph.completeness}, walls_are_boundary "
                f"{str(c.csph.walls_are_boundary).lower()}, conditioning {c.csph.conditioning}), so every "
                f"particle would use plain SPH; lower scheme.csph.completeness, set walls_are_boundary: false, "
                f"or use scheme.gradient: tsph."
            ])

    def _check(self):
        check_state(self)

    def step(self, dt_max: float | None = None) -> float:
        """Advance one step (no longer than dt_max) and return its size."""
        if self.wall_motions is not None:
            # the acoustic limit and (MPI) the rebuild plan count the walls' speed
            self.system.wall_speed = self.wall_motions.largest_speed(self.time)
        self.limits_at_step_start = self.integrator.step_limits()
        dt = self.integrator.stable_step(self.limits_at_step_start)
        if dt_max is not None and dt > dt_max:
            dt = dt_max
        if self.inflow is not None:
            self.inflow.before_step(self.state, self.time, dt)
            self.system.reserve_speed = self.inflow.largest_speed()
        if self.wall_motions is not None:
            self.wall_motions.before_step(self.state, self.time, dt)
        try:
            self.integrator.step(dt)
        except ViscousSolveFailed as failed:
            raise viscous_solve_stop(self, failed, dt) from None
        if self.inflow is not None and self.inflow.after_step(self.state, self.time + dt, dt):
            self.system.neighbours.reference_position = None  # new rows: rebuild (and, in parallel, re-halo)
        self.time += dt
        self.step_count += 1
        self.dt = dt
        self._check()
        return dt

    def advance_to(self, t_end: float, on_step=None) -> None:
        """Step until time t_end, landing on it exactly."""
        while self.time < t_end * (1 - 1e-12) - 1e-300:
            max_steps = self.options.max_steps
            if max_steps is not None and self.step_count >= max_steps:
                return
            remaining = t_end - self.time
            dt = self.integrator.stable_step()
            # avoid a sliver of a step just before t_end
            if remaining < 1.5 * dt and remaining > dt * (1 + 1e-9):
                dt = 0.5 * remaining
            self.step(min(dt, remaining))
            if on_step is not None:
                on_step(self)

    def state_dict(self) -> dict:
        """What a checkpoint holds of the simulation besides the particles: the step, time and time step,
        the integrator's and the inlets' state, and the positions the neighbour list was last built at."""
        out = {"time": float(self.time), "step": int(self.step_count), "dt": float(self.dt),
               "integrator": self.integrator.state_dict(),
               "neighbour_reference": self.system.neighbours.reference_position}
        if self.inflow is not None:
            out["inflow"] = self.inflow.state_dict()
        return out

    def load_state(self, state: dict) -> bool:
        """Take a state_dict (the particles already in place); whether the rates must be evaluated afresh
        (the integrator's load_state)."""
        self.time = float(state["time"])
        self.step_count = int(state["step"])
        self.dt = float(state["dt"])
        fresh_rates = self.integrator.load_state(state["integrator"])
        if self.inflow is not None and state.get("inflow") is not None:
            self.inflow.load_state(state["inflow"])
        return fresh_rates

    def particle_counts(self) -> dict[str, int]:
        """Particles of the whole run (all ranks) by kind, now."""
        s = self.state
        kind = s.kind[: s.n_owned]
        local = counts_by_kind(kind)
        total = self.system.comm.sum(np.array(list(local.values()), dtype=np.int64))  # one reduction for all
        return {name: int(n) for name, n in zip(local, total)}

    @property
    def particle_count(self) -> int:
        """Particles of the whole run (all ranks)."""
        return int(self.system.comm.sum(self.state.n_owned))
