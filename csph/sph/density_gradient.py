"""The renormalised density gradient of delta-SPH (Antuono et al. 2010), compiled per dimension and
periodicity like the fused pair loops.

gradient_i = M_i^{-1} sum_j V_j (rho_j - rho_i) grad_i W_ij, M_i = sum_j V_j x_ji (x) grad_i W_ij, over
fluid neighbours j; exact for a linear density field. A singular or ill-conditioned M_i (det below 1e-3
of the product of its diagonal: the fluid neighbours nearly in a plane, as in the first layers out of a
nozzle) gives a zero gradient, so the delta-SPH term falls back to Molteni & Colagrossi's there.

The loop body has no data-dependent branch (the kernel clamped with max(2 - q, 0), walls weighted by 0,
the branch-free minimum image), so LLVM vectorises it; a generic loop with those branches costs more than
the whole fused momentum loop on the paper's Table 1 drop (docs/performance.md).

The loop takes its arrays in the named groups of csph.sph.groups, `Particles` (positions, kinds and
volumes), `NeighbourRows` and `KernelSupport`, and writes the gradient into an (n, dim) array.
"""

from __future__ import annotations

import functools

import numba as nb

from csph.physics.kernels import gradient_factor_of, gradient_scale, kernel_factor
from csph.sph.compile import FASTMATH
from csph.sph.kinds import FLUID
from csph.sph.loop_options import LoopOptions
from csph.sph.pair_terms import add_renormalisation, pair_geometry


@nb.njit(cache=True, inline="always")
def renormalised_solve(three, m00, m01, m02, m11, m12, m22, b0, b1, b2):
    """M^{-1} b for the symmetric renormalisation matrix M (3x3, or its 2x2 block in 2D), or zero where
    M is singular or ill-conditioned: det(M) below 1e-3 of the product of its diagonal."""
    if three:
        c00 = m11 * m22 - m12 * m12
        c01 = m02 * m12 - m01 * m22
        c02 = m01 * m12 - m02 * m11
        det = m00 * c00 + m01 * c01 + m02 * c02
        scale = m00 * m11 * m22
        if scale > 0.0 and det > 1e-3 * scale:
            c11 = m00 * m22 - m02 * m02
            c12 = m01 * m02 - m00 * m12
            c22 = m00 * m11 - m01 * m01
            return ((c00 * b0 + c01 * b1 + c02 * b2) / det, (c01 * b0 + c11 * b1 + c12 * b2) / det,
                    (c02 * b0 + c12 * b1 + c22 * b2) / det)
        return 0.0, 0.0, 0.0
    det = m00 * m11 - m01 * m01
    scale = m00 * m11
    if scale > 0.0 and det > 1e-3 * scale:
        return (m11 * b0 - m01 * b1) / det, (m00 * b1 - m01 * b0) / det, 0.0
    return 0.0, 0.0, 0.0


def density_gradient_kernel(options: LoopOptions):
    """The pass for the run's dimension and periodicity; called as
    kernel(particles: Particles, neighbours: NeighbourRows, support: KernelSupport, gradient)."""
    return _density_gradient_kernel(options.check().dim, bool(options.periodic))


@functools.lru_cache(maxsize=None)
def _density_gradient_kernel(dim: int, periodic: bool):
    three = dim == 3
    with_period = periodic

    @nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
    def density_gradient(particles, neighbours, support, gradient):
        position = particles.position
        density = particles.density
        mass = particles.mass
        kind = particles.kind
        start = neighbours.start
        index = neighbours.index
        h = support.h
        period = support.period
        inverse_period = support.inverse_period
        w0 = kernel_factor(dim, h)
        f_scale = gradient_scale(w0, h)
        inv_h = 1.0 / h
        for i in nb.prange(neighbours.rows):
            for d in range(dim):
                gradient[i, d] = 0.0
            if kind[i] != FLUID:
                continue
            rho_i = density[i]
            m00 = m01 = m02 = m11 = m12 = m22 = 0.0
            b0 = b1 = b2 = 0.0
            for s in range(start[i], start[i + 1]):
                j = index[s]
                dx, dy, dz, _, _, t = pair_geometry(position, i, j, three, with_period, period, inverse_period, inv_h)
                fluid_j = 1.0 if kind[j] == FLUID else 0.0
                # V_j F, fluid neighbours only
                f = gradient_factor_of(t, f_scale) * fluid_j * mass[j] / density[j]
                m00, m01, m02, m11, m12, m22, b0, b1, b2 = add_renormalisation(
                    three, f, dx, dy, dz, density[j] - rho_i, m00, m01, m02, m11, m12, m22, b0, b1, b2)
            g0, g1, g2 = renormalised_solve(three, m00, m01, m02, m11, m12, m22, b0, b1, b2)
            gradient[i, 0] = g0
            gradient[i, 1] = g1
            if three:
                gradient[i, 2] = g2

    return density_gradient
