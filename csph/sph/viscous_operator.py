"""The solvent's viscous acceleration as an operator on the velocity, and the vector kernels of the Krylov
solvers that invert I - theta dt of it (csph.engine.viscous_solve, time.viscosity: implicit).

The operator is the rates loop of csph.sph.pair_rates with every term but the solvent's removed at compile
time (no pressure, artificial viscosity, continuity or body force), so the implicit solve inverts exactly
the viscous term an explicit run adds:
- morris: one pass, Morris et al.'s Laplacian;
- stress: the velocity gradient of fluid and wall rows, eta (L + L^T) (csph.sph.passes.newtonian_stress),
  then its divergence (paper eq. 17);
- split: the velocity gradient, then Morris's Laplacian plus div(eta L^T).
Walls enter with their ghost velocity (csph.sph.wall_values), inlet reserves with their own.

The vector kernels work on a list of rows (the fluid's: a filling mould's walls are most of its rows) and
leave the others as they are; fluid_part sets the rows the operator reads.
"""

from __future__ import annotations

import functools

import numba as nb

from csph.physics.kernels import gradient_factor_of, gradient_scale, kernel_factor
from csph.sph.compile import FASTMATH
from csph.sph.kinds import FLUID
from csph.sph.loop_options import (
    DIFFUSION_NONE,
    VISCOSITY_MORRIS,
    VISCOSITY_SPLIT,
    VISCOSITY_STRESS,
    LoopOptions,
)
from csph.sph.pair_rates import RatePass, rate_pass_kernel
from csph.sph.pair_terms import morris_viscosity_factor, pair_geometry


def operator_passes(options: LoopOptions, viscous_form: int):
    """(gradient pass or None, momentum pass) of the viscous operator for `viscous_form` (VISCOSITY_*),
    compiled for the run's dimension, periodicity and gradient scheme."""
    o = options.check()
    if viscous_form == VISCOSITY_MORRIS:
        # Morris's term takes the plain kernel gradient on every branch
        return None, rate_pass_kernel(RatePass(o.dim, o.periodic, False, DIFFUSION_NONE, False, False, False, True,
                                               False, False, True, False, False))
    if viscous_form not in (VISCOSITY_STRESS, VISCOSITY_SPLIT):
        raise ValueError(f"no viscous operator for the viscous form {viscous_form}")
    gradient = rate_pass_kernel(RatePass(o.dim, o.periodic, o.corrected_gradient, DIFFUSION_NONE, False, True, True,
                                         False, False, False, False, False, False))
    split = viscous_form == VISCOSITY_SPLIT
    momentum = rate_pass_kernel(RatePass(o.dim, o.periodic, o.corrected_gradient, DIFFUSION_NONE, False, False, False,
                                         True, not split, False, split, split, False))
    return gradient, momentum


def morris_diagonal_kernel(options: LoopOptions):
    """morris_diagonal(particles, neighbours, support, dynamic_viscosity, diagonal), compiled for the run's
    dimension and periodicity: diagonal[i] = -sum_j 2 eta m_j F / (rho_i rho_j) over every neighbour j of
    fluid row i, minus the diagonal of Morris's operator (a wall's ghost velocity taken as given): the
    Jacobi preconditioner's scale for every viscous form."""
    o = options.check()
    return _morris_diagonal_kernel(o.dim, bool(o.periodic))


@functools.cache
def _morris_diagonal_kernel(dim: int, periodic: bool):
    three = dim == 3
    with_period = periodic

    @nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
    def morris_diagonal(particles, neighbours, support, dynamic_viscosity, diagonal):
        position = particles.position
        density = particles.density
        mass = particles.mass
        kind = particles.kind
        start = neighbours.start
        index = neighbours.index
        h = support.h
        w0 = kernel_factor(dim, h)
        f_scale = gradient_scale(w0, h)
        inv_h = 1.0 / h
        two_eta = 2.0 * dynamic_viscosity
        for i in nb.prange(neighbours.rows):
            diagonal[i] = 0.0
            if kind[i] != FLUID:
                continue
            rho_i = density[i]
            total = 0.0
            for s in range(start[i], start[i + 1]):
                j = index[s]
                _, _, _, _, _, t = pair_geometry(position, i, j, three, with_period, support.period,
                                                 support.inverse_period, inv_h)
                total -= morris_viscosity_factor(two_eta, mass[j] * gradient_factor_of(t, f_scale), rho_i,
                                                 density[j])
            diagonal[i] = total

    return morris_diagonal


@nb.njit(cache=True, parallel=True)
def fluid_dot(a, b, rows):
    """sum over the rows listed (the fluid's) of a_i . b_i."""
    total = 0.0
    dim = a.shape[1]
    for k in nb.prange(rows.shape[0]):
        i = rows[k]
        row = 0.0
        for d in range(dim):
            row += float(a[i, d]) * float(b[i, d])
        total += row
    return total


@nb.njit(cache=True, parallel=True)
def mass_dot(a, b, mass, rows):
    """sum over the rows listed of m_i a_i . b_i: the inner product in which Morris's operator without walls is
    symmetric."""
    total = 0.0
    dim = a.shape[1]
    for k in nb.prange(rows.shape[0]):
        i = rows[k]
        row = 0.0
        for d in range(dim):
            row += float(a[i, d]) * float(b[i, d])
        total += float(mass[i]) * row
    return total


@nb.njit(cache=True, parallel=True)
def combine(out, a, alpha, b, rows):
    """out = a + alpha b on the rows listed (out may be a or b)."""
    dim = a.shape[1]
    for k in nb.prange(rows.shape[0]):
        i = rows[k]
        for d in range(dim):
            out[i, d] = a[i, d] + alpha * b[i, d]


@nb.njit(cache=True, parallel=True)
def copy_rows(out, a, rows):
    """out = a on the rows listed."""
    dim = a.shape[1]
    for k in nb.prange(rows.shape[0]):
        i = rows[k]
        for d in range(dim):
            out[i, d] = a[i, d]


@nb.njit(cache=True, parallel=True)
def scale(out, factor, rows):
    """out = factor out on the rows listed."""
    dim = out.shape[1]
    for k in nb.prange(rows.shape[0]):
        i = rows[k]
        for d in range(dim):
            out[i, d] *= factor


@nb.njit(cache=True, parallel=True)
def combine3(out, a, alpha, b, beta, c, rows):
    """out = a + alpha b + beta c on the rows listed (out may be any of them)."""
    dim = a.shape[1]
    for k in nb.prange(rows.shape[0]):
        i = rows[k]
        for d in range(dim):
            out[i, d] = a[i, d] + alpha * b[i, d] + beta * c[i, d]


@nb.njit(cache=True, parallel=True)
def precondition(out, a, diagonal, theta_dt, rows):
    """out = a / (1 + theta dt diagonal) on the rows listed: Jacobi for I - theta dt (the operator)."""
    dim = a.shape[1]
    for k in nb.prange(rows.shape[0]):
        i = rows[k]
        scale = 1.0 / (1.0 + theta_dt * diagonal[i])
        for d in range(dim):
            out[i, d] = a[i, d] * scale


@nb.njit(cache=True, parallel=True)
def fluid_part(out, source, kind, n, keep_others):
    """out = source on the fluid rows of the first n; on the other rows zero, or with keep_others source there
    too (the walls' and reserves' own velocities, for the operator's affine part)."""
    dim = source.shape[1]
    for i in nb.prange(n):
        fluid = kind[i] == FLUID
        for d in range(dim):
            if fluid or keep_others:
                out[i, d] = source[i, d]
            else:
                out[i, d] = 0.0


@nb.njit(cache=True, parallel=True)
def largest_change(velocity, velocity_start, rows):
    """max over the rows listed of |u_i - u0_i|^2."""
    largest = 0.0
    dim = velocity.shape[1]
    for k in nb.prange(rows.shape[0]):
        i = rows[k]
        s = 0.0
        for d in range(dim):
            du = float(velocity[i, d]) - float(velocity_start[i, d])
            s += du * du
        largest = max(largest, s)
    return largest


@nb.njit(cache=True)
def frozen_difference(out, limited, frozen, fell_back, rows):
    """out = limited - frozen on the first `rows` rows whose mirror fit stood (fell_back 0 or 1), zero on the
    others; whether any row differs."""
    differs = False
    for i in range(rows):
        for d in range(out.shape[1]):
            value = limited[i, d] - frozen[i, d] if fell_back[i] < 2 else 0.0
            out[i, d] = value
            if value != 0.0:
                differs = True
    return differs


@nb.njit(cache=True, parallel=True)
def add_rows(out, a, rows):
    """out += a on the first `rows` rows."""
    dim = a.shape[1]
    for i in nb.prange(rows):
        for d in range(dim):
            out[i, d] += a[i, d]
