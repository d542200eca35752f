"""Implicit solvent viscosity (time.viscosity: implicit): the solve of (I - theta dt A) u = rhs for the fluid's
velocity, A the solvent's viscous operator of csph.sph.viscous_operator at the state of the step's midpoint.

A is affine in the fluid's velocity: walls enter with their ghost velocity 2 u_wall - (the fluid's Shepard
average), inlet reserves with their own velocity, so A u = L u + b with L linear. The integrator applies A
itself once a step (to u^n) and gets A of each stage's solution from that solve's residual; a solve starts
from a guess whose A the caller knows, so its first residual costs nothing, and its iterations apply L alone
to search directions (the other rows at rest); the solves invert I - theta dt L with the Krylov method the operator allows:
- preconditioned conjugate gradients in the mass-weighted inner product sum_i m_i u_i . v_i, in which
  Morris's operator is symmetric, where no wall takes part (periodic boxes, free jets);
- preconditioned BiCGSTAB (van der Vorst 1992) otherwise: the ghost velocities, the stress form and the
  corrected gradient make the operator non-symmetric.
Both take the Jacobi preconditioner 1 + theta dt (minus Morris's diagonal) and stop when the residual's
norm is below time.viscous_tolerance times the right-hand side's. Every application exchanges the halo of
its vector (MPI) and every inner product is one reduction, so each rank iterates alike; the iterations are
deterministic, so a restarted run continues bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from csph.physics.rheology import stress_components
from csph.sph import passes
from csph.sph.groups import NeighbourRows
from csph.sph.kinds import FLUID, WALL
from csph.sph.loop_options import VISCOSITY_MORRIS, VISCOSITY_STRESS, VISCOUS_FORMS
from csph.sph.mirror_walls import mirror_values_kernel
from csph.sph.pair_rates import PairFields, PairParameters, PairRates
from csph.sph.viscous_operator import (
    add_rows,
    combine,
    combine3,
    copy_rows,
    fluid_dot,
    fluid_part,
    frozen_difference,
    mass_dot,
    morris_diagonal_kernel,
    operator_passes,
    precondition,
    scale,
)
from csph.sph.wall_values import (
    WallFields,
    WallParameters,
    WallValues,
    wall_values_kernel,
)


class ViscousSolveFailed(Exception):
    """A solve that did not reach its tolerance within its iteration cap (or broke down)."""

    def __init__(self, stage: str, iterations: int, residual: float, tolerance: float):
        super().__init__(f"{stage}: residual {residual:.3g} after {iterations} iterations")
        self.stage, self.iterations, self.residual, self.tolerance = stage, iterations, residual, tolerance


class ViscousSolve:
    """The operator and the solver of one run's System; the integrator calls prepare, apply and solve."""

    def __init__(self, system):
        self.system = system
        o = system.options
        s = system.state
        self.form = VISCOUS_FORMS[o.viscous_form]
        self.viscosity = float(o.dynamic_viscosity)
        self.tolerance = float(o.viscous_tolerance)
        self.max_iterations = int(o.viscous_max_iterations)
        self.gradient_pass, self.momentum_pass = operator_passes(system.loops, self.form)
        self.morris_diagonal = morris_diagonal_kernel(system.loops)
        # a wall's ghost velocity couples the fluid rows around it unsymmetrically
        walls = system.comm.any(bool(np.any(s.kind[: s.n_owned] == WALL)))
        self.symmetric = self.form == VISCOSITY_MORRIS and not walls
        self.method = "cg" if self.symmetric else "bicgstab"
        if system.has_walls:
            self.ghost_pass = wall_values_kernel(system.loops._replace(polymer=False))
        # mirror walls: the vector's ghost velocities at the mirror points too, as the explicit step takes them,
        # with each row's fit and the limits' effect frozen at the prepared state, so that the operator stays
        # linear in its vector (the limits and the approach rule depend on the velocity)
        self.mirror_ghost_pass = self.mirror_choice_pass = None
        if system.mirror_walls:
            loops = system.loops._replace(polymer=False)
            self.mirror_ghost_pass = mirror_values_kernel(loops, o.viscous_form == "stress", frozen=True)
            self.mirror_choice_pass = mirror_values_kernel(loops, o.viscous_form == "stress")
        self.mirror_limited = False  # whether the limits changed a ghost velocity at the prepared state
        s.enable_viscous_solve(stress_components(s.dim) if self.form != VISCOSITY_MORRIS else 0)
        self._no_polymer = np.zeros((0, 0, 0), dtype=s.real)
        self._no_pressure = np.zeros(0, dtype=s.real)
        self._no_rows = np.zeros((0, s.dim), dtype=s.real)
        self._no_stress = np.zeros((0, stress_components(s.dim)), dtype=s.real)
        self._no_gradient = np.zeros((0, s.dim * s.dim), dtype=s.real)
        self._zero_force = np.zeros(s.dim)
        self._vectors: dict[str, np.ndarray] = {}
        self.diagonal = None  # the preconditioner's, of the prepared state
        self.rows = np.zeros(0, dtype=np.int64)  # the fluid rows of the prepared state
        self._rows_of = None  # (neighbour-list build, owned rows) the fluid rows were listed at
        # what the last solve took, and the run's totals (diagnostics.csv, csph bench, studies)
        self.iterations = 0
        self.total_iterations = 0
        self.solves = 0
        self.rows_iterations = 0  # since the last diagnostics row
        self.rows_solves = 0
        self.rows_residual = 0.0

    # ---------------------------------------------------------------- work vectors

    def vector(self, name: str) -> np.ndarray:
        """A work vector of the owned rows' shape (reallocated when the particles change)."""
        s = self.system.state
        v = self._vectors.get(name)
        if v is None or v.shape[0] != s.n_owned:
            v = np.zeros((s.n_owned, s.dim), dtype=s.real)
            self._vectors[name] = v
        return v

    # ---------------------------------------------------------------- the operator

    def _operator(self, out: np.ndarray, affine: bool) -> None:
        """out = A of the field in state.viscous_iterate (its non-fluid rows as the caller set them); affine: the
        constant part of the mirror walls' frozen limits too."""
        sys = self.system
        s = sys.state
        comm = sys.comm
        nl = sys.neighbours
        rows = sys.active_rows
        comm.exchange_halo(s, ("viscous_iterate",), moving_only=True)
        ghost = s.viscous_iterate
        neighbours = NeighbourRows(nl.start, nl.index, rows)
        support = sys.kernel_support()
        if sys.has_walls:
            # the ghost velocities of the vector (its wall pressures go to a scratch row)
            self.ghost_pass(WallFields(s.position, s.viscous_iterate, s.density, s.kind), neighbours, support,
                            WallParameters(sys.rest_pressure, self._zero_force, False),
                            WallValues(s.viscous_pressure, s.viscous_ghost, self._no_polymer))
            if self.mirror_ghost_pass is not None:
                sys.mirror_pass(self.mirror_ghost_pass, s.viscous_iterate, s.viscous_pressure, s.viscous_pressure,
                                s.viscous_ghost, self._no_polymer, rows)
                if affine and self.mirror_limited:
                    add_rows(s.viscous_ghost, self._vectors["mirror_limits"], rows)
            comm.exchange_halo(s, ("viscous_ghost",))
            ghost = s.viscous_ghost
        parameters = PairParameters(0.0, 0.0, 0.0, 0.0, 0.0, self.viscosity, self._zero_force)
        gradient = self._no_gradient
        stress = self._no_stress
        if self.gradient_pass is not None:
            self.gradient_pass(PairFields(s.position, s.viscous_iterate, ghost, s.density, self._no_pressure, s.mass,
                                          s.kind, self._no_rows, self._no_stress, self._no_gradient, s.correction,
                                          s.corrected),
                               neighbours, support, parameters,
                               PairRates(self._no_pressure, self._no_rows, s.viscous_gradient))
            if self.form == VISCOSITY_STRESS:
                passes.newtonian_stress(s.viscous_gradient, s.kind, rows, self.viscosity, s.viscous_stress)
                comm.exchange_halo(s, ("viscous_stress",))
                stress = s.viscous_stress
            else:
                comm.exchange_halo(s, ("viscous_gradient",))
                gradient = s.viscous_gradient
        self.momentum_pass(PairFields(s.position, s.viscous_iterate, ghost, s.density, self._no_pressure, s.mass, s.kind,
                                      self._no_rows, stress, gradient, s.correction, s.corrected),
                           neighbours, support, parameters, PairRates(self._no_pressure, out, self._no_gradient))

    def apply(self, vector: np.ndarray, out: np.ndarray) -> None:
        """out = L vector on the fluid rows: the linear part of the operator (the other rows taken at rest)."""
        s = self.system.state
        fluid_part(s.viscous_iterate, vector, s.kind, self.system.active_rows, False)
        self._operator(out, False)

    def apply_affine(self, vector: np.ndarray, out: np.ndarray) -> None:
        """out = A vector = L vector + b on the fluid rows: the walls and inlet reserves at their own velocity."""
        s = self.system.state
        fluid_part(s.viscous_iterate, s.velocity, s.kind, self.system.active_rows, True)
        copy_rows(s.viscous_iterate, vector, self.rows)
        self._operator(out, True)

    def prepare(self) -> None:
        """Take the present state (positions, densities, the neighbour list) as the operator's: the fluid
        rows the vectors live on (listed anew after each neighbour-list build, the only time particles
        change rows or kinds), and the preconditioner's diagonal."""
        sys = self.system
        s = sys.state
        nl = sys.neighbours
        listed_at = (nl.builds, s.n_owned)
        if self._rows_of != listed_at:
            self.rows = np.flatnonzero(s.kind[: s.n_owned] == FLUID)
            self._rows_of = listed_at
        diagonal = self._vectors.get("diagonal")
        if diagonal is None or diagonal.shape[0] != s.n_owned:
            diagonal = self._vectors["diagonal"] = np.zeros(s.n_owned)
        self.morris_diagonal(sys.particles(), NeighbourRows(nl.start, nl.index, sys.active_rows), sys.kernel_support(),
                             self.viscosity, diagonal)
        self.diagonal = diagonal
        if self.mirror_choice_pass is not None:
            self._freeze_mirror_limits()

    def _freeze_mirror_limits(self) -> None:
        """Each mirror wall row's fit chosen at the present velocity, and what the velocity-dependent limits add
        to its ghost velocity there (the limited pass less the frozen one): a constant of the affine operator,
        so that A u at the present state is the explicit step's term."""
        sys = self.system
        s = sys.state
        rows = sys.active_rows
        limited, frozen = self.vector("mirror_limited"), self.vector("mirror_frozen")
        sys.mirror_pass(self.mirror_choice_pass, s.velocity, s.pressure, s.viscous_pressure, limited,
                        self._no_polymer, rows)
        sys.mirror_pass(self.mirror_ghost_pass, s.velocity, s.pressure, s.viscous_pressure, frozen,
                        self._no_polymer, rows)
        limits = self.vector("mirror_limits")
        self.mirror_limited = frozen_difference(limits, limited, frozen, s.mirror_fell_back, rows)

    def solution_operator(self, theta_dt: float, rhs: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
        """out = A x for the last solve's solution x, from its residual r = rhs - (x - theta dt A x) without
        applying the operator: A x = (x - rhs + r) / (theta dt)."""
        combine3(out, x, -1.0, rhs, 1.0, self._vectors["r"], self.rows)
        scale(out, 1.0 / theta_dt, self.rows)

    # ---------------------------------------------------------------- the solve

    def _shifted(self, theta_dt: float, vector: np.ndarray, out: np.ndarray) -> None:
        """out = (I - theta dt L) vector."""
        self.apply(vector, out)
        combine(out, vector, -theta_dt, out, self.rows)

    def _dot(self, a, b) -> float:
        s = self.system.state
        if self.symmetric:
            return mass_dot(a, b, s.mass, self.rows)
        return fluid_dot(a, b, self.rows)

    def _norm(self, a) -> float:
        return math.sqrt(max(float(self.system.comm.sum(fluid_dot(a, a, self.rows))), 0.0))

    def solve(self, theta_dt: float, rhs: np.ndarray, x: np.ndarray, guess_operator: np.ndarray, stage: str) -> int:
        """x <- the solution of x - theta dt A x = rhs on the fluid rows, from the guess in x whose A x the caller
        gives (guess_operator: known from earlier stages, so the first residual costs no application); the
        number of iterations, the residual left in the "r" vector (solution_operator). The iterations apply
        only L, to search directions. ViscousSolveFailed when time.viscous_max_iterations do not reach the
        tolerance."""
        r = self.vector("r")
        combine3(r, rhs, -1.0, x, theta_dt, guess_operator, self.rows)
        rhs_norm = self._norm(rhs)
        if self.symmetric:
            iterations, residual = self._cg(theta_dt, x, rhs_norm)
        else:
            iterations, residual = self._bicgstab(theta_dt, x, rhs_norm)
        relative = residual / rhs_norm if rhs_norm > 0 else 0.0
        if not (relative <= self.tolerance):
            raise ViscousSolveFailed(stage, iterations, relative, self.tolerance)
        self.iterations = iterations
        self.total_iterations += iterations
        self.solves += 1
        self.rows_iterations += iterations
        self.rows_solves += 1
        self.rows_residual = max(self.rows_residual, relative)
        return iterations

    def _cg(self, theta_dt, x, rhs_norm):
        """Jacobi-preconditioned conjugate gradients in the mass-weighted inner product, from the residual in
        the "r" vector."""
        comm = self.system.comm
        rows = self.rows
        r, z, p, q = self.vector("r"), self.vector("z"), self.vector("p"), self.vector("q")
        target = self.tolerance * rhs_norm
        residual = self._norm(r)
        if residual <= target:
            return 0, residual
        precondition(z, r, self.diagonal, theta_dt, rows)
        copy_rows(p, z, rows)
        rz = float(comm.sum(self._dot(r, z)))
        for k in range(1, self.max_iterations + 1):
            self._shifted(theta_dt, p, q)
            pq = float(comm.sum(self._dot(p, q)))
            if not pq > 0.0:
                return k, math.inf
            alpha = rz / pq
            combine(x, x, alpha, p, rows)
            combine(r, r, -alpha, q, rows)
            residual = self._norm(r)
            if residual <= target:
                return k, residual
            precondition(z, r, self.diagonal, theta_dt, rows)
            rz_next = float(comm.sum(self._dot(r, z)))
            combine(p, z, rz_next / rz, p, rows)
            rz = rz_next
        return self.max_iterations, residual

    def _bicgstab(self, theta_dt, x, rhs_norm):
        """Jacobi-preconditioned (right) BiCGSTAB from the residual in the "r" vector; two applications of L an
        iteration."""
        comm = self.system.comm
        rows = self.rows
        r, shadow, p, v = self.vector("r"), self.vector("shadow"), self.vector("p"), self.vector("v")
        y, t = self.vector("y"), self.vector("t")
        target = self.tolerance * rhs_norm
        residual = self._norm(r)
        if residual <= target:
            return 0, residual
        copy_rows(shadow, r, rows)
        p[:] = 0.0
        v[:] = 0.0
        rho = alpha = omega = 1.0
        for k in range(1, self.max_iterations + 1):
            rho_next = float(comm.sum(fluid_dot(shadow, r, rows)))
            if rho_next == 0.0 or not math.isfinite(rho_next):
                return k, math.inf
            beta = (rho_next / rho) * (alpha / omega)
            combine3(p, r, beta, p, -beta * omega, v, rows)
            precondition(y, p, self.diagonal, theta_dt, rows)
            self._shifted(theta_dt, y, v)
            shadow_v = float(comm.sum(fluid_dot(shadow, v, rows)))
            if shadow_v == 0.0 or not math.isfinite(shadow_v):
                return k, math.inf
            alpha = rho_next / shadow_v
            combine(x, x, alpha, y, rows)
            combine(r, r, -alpha, v, rows)
            residual = self._norm(r)
            if residual <= target:
                return k, residual
            precondition(y, r, self.diagonal, theta_dt, rows)
            self._shifted(theta_dt, y, t)
            tr, tt = (float(x_) for x_ in comm.sum(np.array([fluid_dot(t, r, rows), fluid_dot(t, t, rows)])))
            if tt == 0.0 or not math.isfinite(tt):
                return k, math.inf
            omega = tr / tt
            combine(x, x, omega, y, rows)
            combine(r, r, -omega, t, rows)
            residual = self._norm(r)
            if residual <= target:
                return k, residual
            if omega == 0.0:
                return k, residual
            rho = rho_next
        return self.max_iterations, residual

    # ---------------------------------------------------------------- diagnostics

    def take_row(self) -> dict:
        """The diagnostics columns since the last row: mean iterations a solve, the largest relative residual."""
        out = {"viscous_iterations": self.rows_iterations / self.rows_solves if self.rows_solves else 0.0,
               "viscous_residual": self.rows_residual}
        self.rows_iterations = self.rows_solves = 0
        self.rows_residual = 0.0
        return out


DIAGNOSTICS_COLUMNS = [("viscous_iterations", "1"), ("viscous_residual", "1")]
