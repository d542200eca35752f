"""The renormalised density gradient of delta-SPH (Antuono et al. 2010), compiled per dimension and
periodicity like the fused pair loops.

gradient_i = M_i^{-1} sum_j V_j (rho_j - rho_i) grad_i W_ij, M_i = sum_j V_j x_ji (x) grad_i W_ij, over
fluid neighbours j; exact for a linear density field. A singular or ill-conditioned M_i (det below 1e-3
of the product of its diagonal: the fluid neighbours nearly in a plane, as in the first layers out of a
nozzle) gives a zero gradient, so the delta-SPH term falls back to Molteni & Colagrossi's there.

The loop body has no data-dependent branch (the kernel clamped with max(2 - q, 0), walls weighted by 0,
the branch-free minimum image), so LLVM vectorises it; it replaced a generic loop that cost more than
the whole fused momentum loop on the paper's Table 1 drop (docs/performance.md).
"""

from __future__ import annotations

import functools

import numba as nb
import numpy as np

from csph.sph.compile import FASTMATH
from csph.sph.kinds import FLUID
from csph.sph.pair_geometry import pair_offset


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


@functools.lru_cache(maxsize=None)
def density_gradient_kernel(dim: int, periodic: bool):
    """The pass for one dimension and periodicity; signature
    (position, density, mass, kind, start, index, n_owned, h, period, inverse_period, gradient)."""
    if dim not in (2, 3):
        raise ValueError(f"dimension must be 2 or 3, not {dim}")
    three = dim == 3
    with_period = bool(periodic)
    w0_numerator = 21.0 / (256.0 * np.pi) if three else 7.0 / (64.0 * np.pi)

    @nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
    def density_gradient(position, density, mass, kind, start, index, n_owned, h, period, inverse_period,
                         gradient):
        w0 = w0_numerator / (h * h * h) if three else w0_numerator / (h * h)
        f_scale = -10.0 * w0 / (h * h)  # grad_i W_ij = F x_ij, F = f_scale (2 - q)^3
        inv_h = 1.0 / h
        for i in nb.prange(n_owned):
            for d in range(dim):
                gradient[i, d] = 0.0
            if kind[i] != FLUID:
                continue
            rho_i = density[i]
            m00 = m01 = m02 = m11 = m12 = m22 = 0.0
            b0 = b1 = b2 = 0.0
            for s in range(start[i], start[i + 1]):
                j = index[s]
                dx, dy, dz = pair_offset(position, i, j, three, with_period, period, inverse_period)
                q = np.sqrt(dx * dx + dy * dy + dz * dz) * inv_h
                t = max(2.0 - q, 0.0)
                fluid_j = 1.0 if kind[j] == FLUID else 0.0
                # V_j F, fluid neighbours only
                f = f_scale * t * t * t * fluid_j * mass[j] / density[j]
                # M = sum V_j (-F) x_ij x_ij^T ; b = sum V_j (rho_j - rho_i) F x_ij
                fx = f * dx
                fy = f * dy
                m00 -= fx * dx
                m01 -= fx * dy
                m11 -= fy * dy
                drho = density[j] - rho_i
                b0 += drho * fx
                b1 += drho * fy
                if three:
                    m02 -= fx * dz
                    m12 -= fy * dz
                    m22 -= f * dz * dz
                    b2 += drho * f * dz
            g0, g1, g2 = renormalised_solve(three, m00, m01, m02, m11, m12, m22, b0, b1, b2)
            gradient[i, 0] = g0
            gradient[i, 1] = g1
            if three:
                gradient[i, 2] = g2

    return density_gradient
