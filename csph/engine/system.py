"""One evaluation of the right-hand side: neighbours, walls, rates."""

from __future__ import annotations

import numba as nb
import numpy as np

from csph.engine.options import Options
from csph.engine.state import ParticleState
from csph.engine.viscous_solve import ViscousSolve
from csph.parallel.serial import SerialCommunicator
from csph.physics.eos import rest_pressure, update_pressure
from csph.physics.rheology import stress_components
from csph.sph import passes, polymer
from csph.sph.correction import (
    GRADIENT_TSPH,
    CorrectionMatrices,
    CorrectionParameters,
    correction_kernel,
)
from csph.sph.density_gradient import density_gradient_kernel
from csph.sph.groups import KernelSupport, NeighbourRows, Particles
from csph.sph.kinds import FLUID, RESERVE, WALL
from csph.sph.loop_options import (
    DIFFUSION_DELTA,
    VISCOSITY_MORRIS,
    VISCOSITY_NONE,
    VISCOSITY_SPLIT,
    VISCOSITY_STRESS,
    LoopOptions,
)
from csph.sph.mirror_walls import (
    FluidCells,
    MirrorFields,
    MirrorGrid,
    MirrorValues,
    bin_fluid,
    fluid_window,
    mirror_values_kernel,
)
from csph.sph.neighbours import NeighbourGrid, NeighbourList
from csph.sph.pair_rates import (
    PairFields,
    PairParameters,
    PairRates,
    fused_rates_kernel,
    gradient_pass_kernel,
    momentum_pass_kernel,
)
from csph.sph.shifting import (
    CarriedFields,
    FieldIncrements,
    ShiftingParameters,
    apply_field_increments,
    apply_shift,
    shifted_field_increments,
    shifting_displacement,
)
from csph.sph.wall_values import (
    WallFields,
    WallParameters,
    WallValues,
    wall_values_kernel,
)

_NO_POLYMER = np.zeros((0, 0, 0))
_NO_MODULI = np.zeros(0)


def loop_options(options: Options, dim: int, periodic) -> LoopOptions:
    """The compile-time options of the run's pair loops (csph.sph.loop_options), from the engine's options and
    the periodic axes: the one key of every kernel factory the run calls."""
    if options.implicit_viscosity:
        # the solvent's term is solved for, not a rate (csph.engine.viscous_solve): the rates loop leaves it out
        viscosity = VISCOSITY_NONE
    elif options.viscous_form == "stress":
        # paper eq. (17): the solvent stress eta (L + L^T), from this evaluation's velocity gradient
        viscosity = VISCOSITY_STRESS
    elif options.dynamic_viscosity <= 0:
        viscosity = VISCOSITY_NONE
    elif options.viscous_form == "split":
        viscosity = VISCOSITY_SPLIT
    else:
        viscosity = VISCOSITY_MORRIS
    return LoopOptions(dim=int(dim), periodic=bool(np.any(periodic)),
                       corrected_gradient=options.gradient_mode != GRADIENT_TSPH,
                       diffusion_form=int(options.diffusion_form), artificial_viscosity=options.av_coefficient > 0,
                       viscosity=viscosity, polymer=bool(options.viscoelastic)).check()


# diagnostics.csv's columns of mirror walls (System.take_mirror_row): the shares of the visited wall rows whose
# mirror point was fitted only linearly, and not at all (eq. (35)'s values kept)
MIRROR_COLUMNS = [("mirror_linear_share", "1"), ("mirror_fallback_share", "1")]


class System:
    """The particles of a run and the compiled passes that give their rates."""

    def __init__(self, options: Options, state: ParticleState, lower, upper, periodic, comm=None):
        self.options = options
        self.state = state
        self.comm = comm or SerialCommunicator()
        self.grid = NeighbourGrid(lower, upper, options.support + options.skin, periodic)
        # one process sees every row, so its list may also last while neighbours move together; wall and
        # reserve rows are read only for their fluid neighbours (eq. 35), except by the stress form of the
        # solvent, which takes the walls' velocity gradient
        # walls that move (block walls with a motion) make every row's displacement count
        self.walls_move = getattr(state, "wall_motion", None) is not None
        self.wall_speed = 0.0  # the largest speed a wall moves at in the coming step [m/s]
        self.neighbours = self.comm.neighbour_list(self.grid, options.support, options.skin,
                                                   boundary_fluid_only=options.viscous_form != "stress",
                                                   walls_move=self.walls_move)
        self.box_length = self.grid.box_length
        self.periodic = self.grid.periodic
        self.body_force = options.body_force_array
        # rho0 |g| [Pa/m]: the mirror walls' pressure may exceed the fluid's by the hydrostatic pressure over the
        # distance to the mirror point
        self.hydrostatic_gradient = float(options.rest_density * np.linalg.norm(self.body_force))
        self.rest_pressure = rest_pressure(options.eos_form, options.rest_density, options.sound_speed,
                                           options.background_pressure, options.tait_exponent)
        # walls and inlet reserves take their pressure (and ghost velocity) from the fluid
        # (on every rank alike: a rank with no wall of its own still reads its halo's walls)
        self.has_walls = self.comm.any(bool(np.any((state.kind == WALL) | (state.kind == RESERVE))))
        if options.diffusion_form == DIFFUSION_DELTA:
            state.enable_density_gradient()
        self.loops = loops = loop_options(options, state.dim, self.periodic)
        # paper eq. (17): solvent stress from the velocity gradient; else Morris's Laplacian form, and with
        # split the divergence of eta L^T besides it (csph.sph.pair_rates), which reads the gradient
        self.stress_viscosity = loops.viscosity == VISCOSITY_STRESS
        self.split_viscosity = loops.viscosity == VISCOSITY_SPLIT
        self.corrected_gradient = loops.corrected_gradient
        if self.corrected_gradient:
            state.enable_correction()
        if options.viscoelastic:
            state.enable_polymer(options.mode_parameters.shape[0], stress_components(state.dim),
                                 log_conformation=options.log_conformation)
        if self.has_walls:
            # walls take pressure, ghost velocity and (viscoelastic runs) polymer stress from the fluid, eq. (35)
            self.wall_values = wall_values_kernel(loops)
        # wall_particles.treatment: mirror: the walls' values at their mirror points, over eq. (35)'s where
        # the mirror point is well supported (csph.sph.mirror_walls)
        self.mirror_walls = options.mirror_walls and self.has_walls
        if self.mirror_walls:
            self.mirror_values = mirror_values_kernel(loops, options.viscous_form == "stress")
            self.mirror_grid = MirrorGrid(lower, upper, options.h, self.periodic)
        # (MPI) a mirror point's support reaches past the wall particle's own by up to twice the wall's depth:
        # the halo covers that much more, so that every rank holds the fluid its walls' mirror points read
        # (a wall particle further than the list's radius behind the surface never has fluid near: a thick
        # block's core does not widen the halo)
        self.halo_reach = 0.0
        if self.mirror_walls:
            walls = state.kind[: state.n_owned] == WALL
            reach = np.sqrt((state.mirror_offset[: state.n_owned][walls] ** 2).sum(axis=1))
            reach = reach[reach <= 2.0 * (options.support + options.skin)]
            self.halo_reach = float(self.comm.max(float(reach.max(initial=0.0))))
            # wall rows the mirror pass fitted quadratically, linearly and not at all since the last row
            self.mirror_fits = np.zeros(3, dtype=np.int64)
        if self.corrected_gradient:
            # with delta-SPH the correction loop also gives the density gradient (one traversal for both)
            self.correction_matrices = correction_kernel(loops)
        elif options.diffusion_form == DIFFUSION_DELTA:
            self.density_gradient = density_gradient_kernel(loops)
        # with Morris's solvent term (or none) the momentum reads only the current state (the polymer stress,
        # if any), so one loop gives the velocity gradient (viscoelastic runs), density rate and momentum
        # together; the stress and split forms need the gradient first and take two passes
        self.fused = loops.fused
        if self.fused:
            self.rates = fused_rates_kernel(loops)
        else:
            self.gradient_rates = gradient_pass_kernel(loops)
            self.momentum_rates = momentum_pass_kernel(loops)
        self._no_stress = np.zeros((0, 0), dtype=state.extra_stress.dtype)  # for loops that read no extra stress
        self.shifting = options.shifting_coefficient > 0
        if self.shifting:
            state.enable_shifting()
        self._shift_increments = None  # buffers of _correct_shifted_fields, sized on first use
        # each mode's G0 where the carried polymer field is tau (its shifted value must stay positive definite)
        self._shift_moduli = (np.ascontiguousarray(options.mode_parameters[:, 0])
                              if options.viscoelastic and not options.log_conformation else _NO_MODULI)
        self.evaluations = 0
        self.reserve_speed = 0.0  # the speed inlet reserves move at in the coming step [m/s]
        # when the neighbour list is rebuilt, and (MPI) what the ranks agree on once a step (csph.parallel.step_plan)
        self.step_plan = self.comm.step_plan(self)
        # time.viscosity: implicit: the solvent's viscous operator and its solver (the integrator drives it)
        self.viscous_solver = ViscousSolve(self) if options.implicit_viscosity else None

    @property
    def active_rows(self) -> int:
        """The rows the passes visit: the owned rows before the list's tail of walls with no neighbours
        (csph.sph.neighbours), all owned rows while there is no list for them."""
        nl = self.neighbours
        s = self.state
        if nl.reference_position is None or nl.start.shape[0] != s.n_owned + 1:
            return s.n_owned
        return nl.active_rows

    @property
    def stepped_rows(self) -> int:
        """The rows the integrator updates: the active rows on one process; under MPI every owned row, as
        the recovery from a stale list (integrator) restores rows from their start-of-step copies after
        migration, which must then hold every row's."""
        return self.step_plan.stepped_rows(self)

    def _rest_dormant_walls(self):
        """Give the walls past the active rows the values the wall pass gives a wall with no fluid
        neighbour (rest pressure, their own velocity as ghost velocity, no polymer stress): the passes
        skip them until the next build, and output shows them as before."""
        s = self.state
        a, n = self.active_rows, s.n_owned
        if a < n:
            s.pressure[a:n] = self.rest_pressure
            s.no_slip_velocity[a:n] = s.velocity[a:n]
            if s.polymer_stress is not None:
                s.polymer_stress[a:n] = 0.0

    def refresh_neighbours(self) -> NeighbourList:
        """The neighbour list, rebuilt if particles moved too far since it was built."""
        s = self.state
        nl = self.neighbours
        if self.step_plan.rebuild_now(nl, s.position, s.n_owned):
            # (MPI: migrate, rebalance and take the halo rows of the new list) sort the particles by cell, so
            # that neighbours sit close in memory
            self.comm.rebuild(s, nl.support + nl.skin + self.halo_reach, self.grid.period,
                              lambda st: nl.spatial_order(st.position, st.kind, st.n_owned))
            nl.build(s.position, s.kind, s.n_owned)
            self._rest_dormant_walls()
        return nl

    def shift_particles(self, dt: float, speed: float):
        """Fickian particle shifting after a step of size dt whose largest fluid speed was `speed`."""
        o = self.options
        s = self.state
        nl = self.refresh_neighbours()
        self.comm.exchange_halo(s, ("position", "density"), moving_only=True)
        n = self.active_rows
        shifting_displacement(self.particles(), NeighbourRows(nl.start, nl.index, n), self.kernel_support(),
                              ShiftingParameters(o.spacing, o.shifting_coefficient * o.h * speed * dt,
                                                 o.shifting_anticlumping, o.shifting_max,
                                                 o.shifting_surface_divergence), s.shift)
        if o.shifting_corrects_fields:
            self._correct_shifted_fields(nl)
        apply_shift(s.position, s.shift, s.kind, n, self.grid.lower, self.grid.box_length, self.periodic)
        self.step_plan.shifted(s.shift, s.kind, n)  # (MPI) the next step's plan counts it

    def _correct_shifted_fields(self, nl):
        """Carry velocity, density and the polymer field to the shifted positions (first-order Taylor), from
        the values before any of them moves."""
        o = self.options
        s = self.state
        carried = ("log_conformation" if o.log_conformation else "polymer_stress",) if o.viscoelastic else ()
        polymer = getattr(s, carried[0]) if carried else _NO_POLYMER
        self.comm.exchange_halo(s, ("velocity",) + carried, moving_only=True)
        n = self.active_rows
        if self._shift_increments is None or self._shift_increments[0].shape[0] < n:
            rows = s.n
            self._shift_increments = (np.zeros((rows, s.dim), dtype=s.velocity.dtype), np.zeros(rows),
                                      np.zeros((rows,) + polymer.shape[1:], dtype=polymer.dtype)
                                      if polymer.shape[0] else _NO_POLYMER)
        du, drho, dpolymer = self._shift_increments
        shifted_field_increments(self.particles(), NeighbourRows(nl.start, nl.index, n), self.kernel_support(),
                                 CarriedFields(s.shift, s.velocity, polymer), FieldIncrements(du, drho, dpolymer))
        apply_field_increments(s.velocity, s.density, polymer, du, drho, dpolymer, n, self._shift_moduli)
        if o.viscoelastic and o.log_conformation:
            polymer.polymer_stress_from_log(s.log_conformation, o.mode_parameters, s.kind, n,
                                                     s.polymer_stress)

    def evaluate(self, stage=None):
        """Rates (acceleration, density_rate) of the current state. `stage`, if given, runs once the
        neighbours, pressures, wall values and correction are those of the present positions and before
        the rates: the implicit viscous solve of the step's midpoint, which sets the velocity they read."""
        o = self.options
        s = self.state
        nl = self.refresh_neighbours()
        # after the rebuild (under MPI particles may have migrated); walls far from the fluid are skipped
        n = self.active_rows
        update_pressure(o.eos_form, s.density, s.pressure, s.kind, FLUID, o.rest_density, o.sound_speed,
                        o.background_pressure, o.tait_exponent, n)
        # the walls read the fluid's polymer stress (eq. 35), so it travels with the first exchange
        # (walls' rows only at rebuilds: their position, velocity and density never change, unless walls
        # move, and their pressure comes with the wall exchange below)
        self.comm.exchange_halo(s, ("position", "velocity", "density", "pressure")
                                + (("polymer_stress",) if o.viscoelastic and self.has_walls else ()),
                                moving_only=True)
        rows = NeighbourRows(nl.start, nl.index, n)
        if self.has_walls:
            self._wall_pass(rows)
        if o.diffusion_form == DIFFUSION_DELTA and not self.corrected_gradient:
            self.density_gradient(self.particles(), rows, self.kernel_support(), s.density_gradient)
        if self.corrected_gradient:
            self.correction_matrices(self.particles(), rows, self.kernel_support(),
                                     CorrectionParameters(o.gradient_mode, o.csph_completeness, o.csph_conditioning,
                                                          o.csph_walls_are_boundary),
                                     CorrectionMatrices(s.correction, s.corrected, s.density_gradient))
        if o.diffusion_form == DIFFUSION_DELTA:
            self.comm.exchange_halo(s, ("density_gradient",), moving_only=True)  # zero on walls
        if stage is not None:
            stage()
        if o.viscoelastic:
            self._viscoelastic_rates()
        elif self.fused:
            self._fused_rates(self._no_stress)
        else:
            self._separate_pass_rates()
        self.evaluations += 1

    def refresh_wall_values(self):
        """The walls' values (pressure, ghost velocity, polymer stress) for the present fluid velocity, after
        the implicit solve has set it (the velocity's halo rows exchanged first)."""
        nl = self.neighbours
        self.comm.exchange_halo(self.state, ("velocity",), moving_only=True)
        if self.has_walls:
            self._wall_pass(NeighbourRows(nl.start, nl.index, self.active_rows))

    def _wall_pass(self, rows):
        """Pressure, ghost velocity and (viscoelastic runs) polymer stress of the walls from the fluid, eq. (35)
        or (mirror walls) at their mirror points, and their halo rows."""
        o = self.options
        s = self.state
        polymer = s.polymer_stress if o.viscoelastic else _NO_POLYMER
        self.wall_values(WallFields(s.position, s.velocity, s.density, s.kind), rows, self.kernel_support(),
                         WallParameters(self.rest_pressure, self.body_force, o.hydrostatic_wall),
                         WallValues(s.pressure, s.no_slip_velocity, polymer))
        if self.mirror_walls:
            self.mirror_pass(self.mirror_values, s.velocity, s.pressure, s.pressure, s.no_slip_velocity, polymer,
                             rows.rows, count=True)
        self.comm.exchange_halo(s, ("pressure", "no_slip_velocity"))

    def mirror_pass(self, kernel, velocity, fluid_pressure, pressure, ghost, polymer, rows, count=False):
        """The mirror walls' values from the fluid's `velocity` and `fluid_pressure` (csph.sph.mirror_walls),
        written into the wall rows of `pressure`, `ghost` and `polymer` that have a well supported mirror
        point; `count`: add the visited and fallen-back wall rows to the diagnostics' counts."""
        s = self.state
        g = self.mirror_grid
        first, window = fluid_window(s.position, s.kind, s.n, g.lower, g.cell_size, g.n_cells, g.periodic)
        cell_start, order, most = bin_fluid(s.position, s.kind, s.n, g.lower, g.cell_size, g.n_cells, first, window,
                                            g.periodic)
        kernel(MirrorFields(s.position, velocity, s.density, s.mass, fluid_pressure, s.kind, s.mirror_offset,
                            s.free_slip, self.neighbours.start, self.hydrostatic_gradient),
               FluidCells(g.lower, g.cell_size, g.n_cells, first, window, g.periodic, cell_start, order,
                          5 ** s.dim * most,
                          16 * nb.get_num_threads()), rows, self.kernel_support(),
               MirrorValues(pressure, ghost, polymer, s.mirror_fell_back))
        if count:
            # (fell_back 3: rows that are no wall or that no fluid reads, not counted)
            self.mirror_fits += np.bincount(s.mirror_fell_back[:rows], minlength=4)[:3]

    def take_mirror_row(self) -> dict:
        """diagnostics.csv's mirror columns since the last row: of the wall rows the mirror pass visited,
        the shares interpolated only linearly and not at all (those kept eq. (35)'s values)."""
        visited = int(self.mirror_fits.sum())
        shares = self.mirror_fits / visited if visited else np.zeros(3)
        self.mirror_fits[:] = 0
        return {"mirror_linear_share": float(shares[1]), "mirror_fallback_share": float(shares[2])}

    def particles(self) -> Particles:
        """Positions, kinds and volumes of the current state (csph.sph.groups), as the kernel sums read them."""
        s = self.state
        return Particles(s.position, s.density, s.mass, s.kind)

    def kernel_support(self) -> KernelSupport:
        """The smoothing length and the minimum image's periods of every pair loop (csph.sph.groups)."""
        return KernelSupport(float(self.options.h), self.grid.period, self.grid.inverse_period)

    def _rate_arguments(self, extra_stress):
        """The argument groups of the rates loop (csph.sph.pair_rates) for the current state."""
        o = self.options
        s = self.state
        nl = self.neighbours
        fields = PairFields(s.position, s.velocity, s.no_slip_velocity if self.has_walls else s.velocity, s.density,
                            s.pressure, s.mass, s.kind, s.density_gradient, extra_stress, s.velocity_gradient,
                            s.correction, s.corrected)
        # the stress form carries the solvent in the extra stress, so the momentum pass adds no viscous term
        parameters = PairParameters(float(o.diffusion_coefficient), float(o.sound_speed), float(o.av_coefficient),
                                    float(o.av_alpha), float(o.av_beta),
                                    0.0 if self.stress_viscosity else float(o.dynamic_viscosity), self.body_force)
        return (fields, NeighbourRows(nl.start, nl.index, self.active_rows), self.kernel_support(), parameters,
                PairRates(s.density_rate, s.acceleration, s.velocity_gradient))

    def _gradient_pass(self):
        """Velocity gradient (27) of fluid and wall rows and density rate (15/25 with diffusion 30)."""
        self.gradient_rates(*self._rate_arguments(self._no_stress))

    def _momentum_pass(self):
        """Momentum (16/26) with the extra stress in s.extra_stress; Morris's solvent term (and with
        viscous_form: split the divergence of eta L^T) unless the solvent stress is already in the extra
        stress (viscous_form: stress)."""
        self.momentum_rates(*self._rate_arguments(self.state.extra_stress))

    def _fused_rates(self, extra_stress):
        """Velocity gradient (viscoelastic runs), density rate and momentum in one loop (csph.sph.pair_rates)."""
        self.rates(*self._rate_arguments(extra_stress))

    def _separate_pass_rates(self):
        """Newtonian rates by separate passes: the velocity gradient (when the stress form needs it) and
        density rate, then momentum; with the stress form (paper eq. 17) the solvent stress is
        eta_N (L + L^T), else the viscous force is Morris's."""
        o = self.options
        s = self.state
        self._gradient_pass()
        if self.stress_viscosity:
            passes.newtonian_stress(s.velocity_gradient, s.kind, self.active_rows, o.dynamic_viscosity, s.extra_stress)
            self.comm.exchange_halo(s, ("extra_stress",))
        elif self.split_viscosity:
            self.comm.exchange_halo(s, ("velocity_gradient",))
        self._momentum_pass()

    def _viscoelastic_rates(self):
        """Velocity gradient (27), polymer stress rates (18), walls' polymer stress (35), then momentum (16)
        with sigma = -p I + solvent stress + sum of the modes. The walls' polymer stress (35) came with
        their pressure in evaluate()."""
        o = self.options
        s = self.state
        n = self.active_rows
        if self.fused:
            # sigma needs only the current polymer stress: sum the modes, then one loop for all rates
            polymer.total_extra_stress(s.polymer_stress, s.velocity_gradient, 0.0, s.kind, n, s.extra_stress)
            self.comm.exchange_halo(s, ("extra_stress",))
            self._fused_rates(s.extra_stress)
        else:
            self._gradient_pass()
            # split: the solvent's force is Morris's plus div(eta L^T) in the momentum pass, not in the stress
            polymer.total_extra_stress(s.polymer_stress, s.velocity_gradient,
                                       0.0 if self.split_viscosity else o.dynamic_viscosity, s.kind, n,
                                       s.extra_stress)
            self.comm.exchange_halo(s, ("extra_stress", "velocity_gradient") if self.split_viscosity
                                    else ("extra_stress",))
            self._momentum_pass()
        if o.log_conformation:
            polymer.log_conformation_rates(o.polymer_model, s.velocity_gradient, s.log_conformation,
                                                    o.mode_parameters, s.kind, n, s.polymer_stress_rate)
        else:
            polymer.polymer_stress_rates(o.polymer_model, s.velocity_gradient, s.polymer_stress, o.mode_parameters,
                                         s.kind, n, s.polymer_stress_rate)
