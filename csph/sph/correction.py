"""Kernel-gradient correction without kernel derivative (paper eq. 24) and the CSPH branch choice (28).

A_i = sum_j V_j x_ji x_ji^T W_ij over fluid and wall neighbours (x_ji = x_j - x_i); the corrected
gradient A_i^{-1} x_ji W_ij reproduces the gradient of any linear field exactly, whatever the
particle disorder. `correction_matrices` stores A_i^{-1} (row-major) and marks which particles use
it:

- scheme.gradient = kgc: every fluid particle whose A_i is well conditioned;
- scheme.gradient = csph: only interior fluid particles, i.e. well conditioned, with a kernel
  completeness sum_j V_j W_ij + V_i W(0) of at least `completeness`, and, with `walls_are_boundary`,
  no wall particle within the support. The rest (free surface, walls) keep plain SPH.

Well conditioned: det(A_i) >= `conditioning` * prod(diag A_i) (a Hadamard ratio, 1 for a diagonal
A, 0 for a singular one); an ill-conditioned or singular A_i falls back to plain SPH.

The loop takes its arrays in named groups of csph.sph.groups, `Particles` (positions, kinds and volumes),
`NeighbourRows` and `KernelSupport`, and of its own: `CorrectionParameters` (the branch choice) and
`CorrectionMatrices` (what it writes).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numba as nb
import numpy as np

from csph.physics.kernels import (
    gradient_factor_of,
    gradient_scale,
    kernel_factor,
    kernel_value,
    kernel_value_of,
)
from csph.sph.compile import FASTMATH
from csph.sph.density_gradient import renormalised_solve
from csph.sph.groups import KernelSupport, NeighbourRows, Particles
from csph.sph.kinds import FLUID, WALL
from csph.sph.loop_options import DIFFUSION_DELTA, LoopOptions
from csph.sph.pair_terms import add_renormalisation, pair_geometry

GRADIENT_TSPH = 0
GRADIENT_KGC = 1
GRADIENT_CSPH = 2
GRADIENT_CODES = {"tsph": GRADIENT_TSPH, "kgc": GRADIENT_KGC, "csph": GRADIENT_CSPH}


class CorrectionParameters(NamedTuple):
    """Which particles use the corrected gradient (scheme.gradient and the CSPH criterion)."""

    mode: int  # GRADIENT_KGC or GRADIENT_CSPH
    completeness: float  # the least kernel completeness of a CSPH interior particle
    conditioning: float  # the least Hadamard ratio det(A_i) / prod(diag A_i)
    walls_are_boundary: bool  # CSPH: a wall particle within the support makes a particle a boundary one


class CorrectionMatrices(NamedTuple):
    """What the loop writes for its rows."""

    correction: np.ndarray  # (n, dim^2) A_i^{-1}, row-major; zero where not corrected
    corrected: np.ndarray  # (n,) bool: the particle uses it
    density_gradient: np.ndarray  # (n, dim) delta-SPH's renormalised gradient; not touched without delta-SPH


def correction_kernel(options: LoopOptions):
    """correction_matrices compiled for the run's dimension and periodicity (the loop then vectorises).

    With delta-SPH diffusion the same traversal of the pairs also gives delta-SPH's renormalised density
    gradient (csph.sph.density_gradient, the same sums over fluid neighbours) into
    `matrices.density_gradient`, so a corrected run with delta-SPH reads its neighbours once for both; else
    that array is not touched. Called as kernel(particles: Particles, neighbours: NeighbourRows,
    support: KernelSupport, parameters: CorrectionParameters, matrices: CorrectionMatrices)."""
    options.check()
    return _correction_kernel(options.dim, bool(options.periodic), options.diffusion_form == DIFFUSION_DELTA)


@functools.lru_cache(maxsize=None)
def _correction_kernel(dim: int, periodic: bool, density_gradient: bool):
    three = dim == 3
    with_period = periodic
    delta = density_gradient

    @nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
    def correction_loop(particles, neighbours, support, parameters, matrices):
        """Fill correction[i] = A_i^{-1} and corrected[i] for the rows visited (and density_gradient[i])."""
        position = particles.position
        density = particles.density
        mass = particles.mass
        kind = particles.kind
        start = neighbours.start
        index = neighbours.index
        h = support.h
        period = support.period
        inverse_period = support.inverse_period
        mode = parameters.mode
        completeness = parameters.completeness
        conditioning = parameters.conditioning
        walls_are_boundary = parameters.walls_are_boundary
        correction = matrices.correction
        corrected = matrices.corrected
        gradient = matrices.density_gradient
        w0 = kernel_factor(dim, h)
        inv_h = 1.0 / h
        f_scale = gradient_scale(w0, h)
        for i in nb.prange(neighbours.rows):
            corrected[i] = False
            for c in range(dim * dim):
                correction[i, c] = 0.0
            if delta:
                for d in range(dim):
                    gradient[i, d] = 0.0
            if kind[i] != FLUID:
                continue
            a00 = 0.0
            a01 = 0.0
            a02 = 0.0
            a11 = 0.0
            a12 = 0.0
            a22 = 0.0
            m00 = m01 = m02 = m11 = m12 = m22 = 0.0
            b0 = b1 = b2 = 0.0
            rho_i = density[i]
            shepard = mass[i] / rho_i * kernel_value(0.0, h, w0)  # the particle itself
            wall_weight = 0.0
            for s in range(start[i], start[i + 1]):
                j = index[s]
                # x_ji = -x_ij
                dx, dy, dz, _, q, t = pair_geometry(position, j, i, three, with_period, period, inverse_period, inv_h)
                volume = mass[j] / density[j]
                vw = volume * kernel_value_of(t, q, w0)  # V_j W_ij, zero beyond 2h
                shepard += vw
                wall_weight += vw if kind[j] == WALL else 0.0
                a00 += vw * dx * dx
                a01 += vw * dx * dy
                a11 += vw * dy * dy
                a02 += vw * dx * dz
                a12 += vw * dy * dz
                a22 += vw * dz * dz
                if delta:
                    # the renormalisation sums over fluid j, with x_ji for x_ij (rho_i - rho_j for rho_j - rho_i)
                    f = gradient_factor_of(t, f_scale) * volume * (1.0 if kind[j] == FLUID else 0.0)
                    m00, m01, m02, m11, m12, m22, b0, b1, b2 = add_renormalisation(
                        three, f, dx, dy, dz, rho_i - density[j], m00, m01, m02, m11, m12, m22, b0, b1, b2)
            if delta:
                g0, g1, g2 = renormalised_solve(three, m00, m01, m02, m11, m12, m22, b0, b1, b2)
                gradient[i, 0] = g0
                gradient[i, 1] = g1
                if three:
                    gradient[i, 2] = g2
            if mode == GRADIENT_CSPH and (shepard < completeness or (walls_are_boundary and wall_weight > 0.0)):
                continue
            if dim == 2:
                det = a00 * a11 - a01 * a01
                scale = a00 * a11
                if scale > 0.0 and det >= conditioning * scale:
                    correction[i, 0] = a11 / det
                    correction[i, 1] = -a01 / det
                    correction[i, 2] = -a01 / det
                    correction[i, 3] = a00 / det
                    corrected[i] = True
            else:
                c00 = a11 * a22 - a12 * a12
                c01 = a02 * a12 - a01 * a22
                c02 = a01 * a12 - a02 * a11
                det = a00 * c00 + a01 * c01 + a02 * c02
                scale = a00 * a11 * a22
                if scale > 0.0 and det >= conditioning * scale:
                    c11 = a00 * a22 - a02 * a02
                    c12 = a01 * a02 - a00 * a12
                    c22 = a00 * a11 - a01 * a01
                    correction[i, 0] = c00 / det
                    correction[i, 1] = c01 / det
                    correction[i, 2] = c02 / det
                    correction[i, 3] = c01 / det
                    correction[i, 4] = c11 / det
                    correction[i, 5] = c12 / det
                    correction[i, 6] = c02 / det
                    correction[i, 7] = c12 / det
                    correction[i, 8] = c22 / det
                    corrected[i] = True

    return correction_loop


def correction_matrices(particles: Particles, neighbours: NeighbourRows, support: KernelSupport,
                        parameters: CorrectionParameters, correction, corrected):
    """Fill correction[i] = A_i^{-1} and corrected[i] for the rows visited (without the density gradient)."""
    kernel = correction_kernel(LoopOptions(particles.position.shape[1], bool(np.any(support.period > 0)),
                                           corrected_gradient=True))
    kernel(particles, neighbours, support, parameters, CorrectionMatrices(correction, corrected, _NO_GRADIENT))


_NO_GRADIENT = np.zeros((0, 3))
