"""Pair loops of one right-hand-side evaluation: the entries the all-pairs reference tests call.

Every loop runs over owned particles i (the first `n_owned`) and their neighbour
list, reads any particle j (halo copies included) and writes only i, so the
loops are thread-safe and need no reduction across particles.

Conventions: x_ij = x_i - x_j, grad_i W_ij = x_ij F(r_ij) (see physics/kernels.py),
V_j = m_j / rho_j, symmetric tensors stored as (xx, yy, xy) in 2D and
(xx, yy, zz, xy, xz, yz) in 3D, velocity_gradient[i, a*dim + b] = du_a/dx_b.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from csph.sph.density_gradient import density_gradient_kernel
from csph.sph.groups import KernelSupport, Particles
from csph.sph.kinds import FLUID, RESERVE, WALL  # noqa: F401  (re-exported)
from csph.sph.loop_options import (  # noqa: F401  (re-exported)
    DIFFUSION_CODES,
    DIFFUSION_DELTA,
    DIFFUSION_MOLTENI,
    DIFFUSION_NONE,
    LoopOptions,
)
from csph.sph.pair_rates import (
    NeighbourRows,
    PairFields,
    PairParameters,
    PairRates,
    RatePass,
    rate_pass_kernel,
)
from csph.sph.wall_values import WallFields, WallParameters, WallValues, wall_values_kernel


def period_arrays(box_length, periodic):
    """(period, inverse period) per axis for the branch-free minimum image of the compiled loops:
    the box length and its inverse on periodic axes, 0 on open ones (as NeighbourGrid stores them)."""
    periodic = np.asarray(periodic, dtype=np.bool_)
    period = np.where(periodic, box_length, 0.0)
    return period, np.where(periodic, 1.0 / np.where(periodic, box_length, 1.0), 0.0)


@nb.njit(cache=True, inline="always")
def sym_index(dim, a, b):
    """Position of component (a, b) in symmetric storage."""
    if a == b:
        return a
    if dim == 2:
        return 2
    if a + b == 1:
        return 3
    if a + b == 2:
        return 4
    return 5


def wall_extrapolation(position, velocity, pressure, density, kind, start, index, n_owned, h,
                       box_length, periodic, rest_pressure, gravity, hydrostatic, no_slip_velocity):
    """Wall pressure and ghost velocity by paper eq. (35) (csph.sph.wall_values, without polymer
    stress): p_w = sum_f p_f w_wf / sum_f w_wf with w = 2h - r over fluid neighbours f only, plus
    rho_f g.(x_w - x_f) with `hydrostatic`; the ghost velocity -sum_f u_f w / sum_f w; fluid rows of
    `no_slip_velocity` are the particle's own velocity."""
    period, inverse_period = period_arrays(box_length, periodic)
    kernel = wall_values_kernel(LoopOptions(position.shape[1], bool(np.any(periodic))))
    kernel(WallFields(position, velocity, density, kind), NeighbourRows(start, index, n_owned),
           KernelSupport(h, period, inverse_period),
           WallParameters(rest_pressure, np.asarray(gravity, dtype=np.float64), hydrostatic),
           WallValues(pressure, no_slip_velocity, _NO_POLYMER))


_NO_POLYMER = np.zeros((0, 0, 0))


def density_gradient(position, density, mass, kind, start, index, n_owned, h, box_length, periodic, gradient):
    """Renormalised density gradient of fluid particles over fluid neighbours (Antuono et al. 2010;
    csph.sph.density_gradient, whose compiled kernel the engine calls directly)."""
    period, inverse_period = period_arrays(box_length, periodic)
    kernel = density_gradient_kernel(LoopOptions(position.shape[1], bool(np.any(periodic))))
    kernel(Particles(position, density, mass, kind), NeighbourRows(start, index, n_owned),
           KernelSupport(h, period, inverse_period), gradient)


def _ghost_or_own(kind, ghost, velocity):
    """The no-slip velocity the rates loop reads: the walls' ghost velocity, every other particle's own (as
    csph.sph.wall_values writes it), from a `ghost` whose non-wall rows may hold anything."""
    return np.where((kind == WALL)[:, None], ghost, velocity)


def velocity_gradient_and_density_rate(position, velocity, no_slip_velocity, density, mass, kind, start, index,
                                       n_owned, h, box_length, periodic, diffusion_form, diffusion_coefficient,
                                       sound_speed, density_grad, need_gradient, correction, corrected,
                                       velocity_gradient, density_rate):
    """Velocity gradient (paper eq. 27, TSPH) of fluid and wall particles, and the density rate
    of fluid particles: continuity (15) plus density diffusion (30).

    velocity_gradient_i = sum_j V_j (u_j - u_i) (x) grad_i W_ij, with wall particles taking
    their ghost velocity (no slip). density_rate_i = rho_i sum_j V_j (u_i - u_j) . grad_i W_ij
    with the walls' own velocity (impermeability), plus zeta h c sum_j V_j psi_ij . grad_i W_ij
    over fluid neighbours, psi_ij = 2 (rho_j - rho_i) x_ji / r^2 (Molteni & Colagrossi) or, for
    delta-SPH, rho_j - rho_i replaced by rho_j - rho_i - (g_i + g_j) . x_ji / 2 with the
    renormalised density gradients g.

    Where corrected[i] (KGC / CSPH, csph.sph.correction), grad_i W_ij in the velocity gradient and
    the continuity term is replaced by the corrected A_i^{-1} x_ji W_ij (paper eqs. 23-24, 28), with
    A_i^{-1} in correction[i] (row-major); the diffusion term keeps the plain gradient (eq. 30).
    An empty `correction` means plain SPH everywhere.
    """
    period, inverse_period = period_arrays(box_length, periodic)
    dim = position.shape[1]
    no_slip_velocity = _ghost_or_own(kind, no_slip_velocity, velocity)
    # the engine builds its passes from its LoopOptions (csph.sph.pair_rates); this entry picks one per call
    kernel = rate_pass_kernel(RatePass(dim, bool(np.any(periodic)), correction.shape[0] > 0, int(diffusion_form),
                                       True, bool(need_gradient), bool(need_gradient), False, False, False, False,
                                       False))
    kernel(PairFields(position, velocity, no_slip_velocity, density, np.zeros(0), mass, kind, density_grad,
                      np.zeros((0, 0)), velocity_gradient, correction, corrected),
           NeighbourRows(start, index, n_owned), KernelSupport(float(h), period, inverse_period),
           PairParameters(float(diffusion_coefficient), float(sound_speed), 0.0, 0.0, 0.0, 0.0, np.zeros(dim)),
           PairRates(density_rate, np.zeros((0, dim)), velocity_gradient))


@nb.njit(cache=True, parallel=True)
def newtonian_stress(velocity_gradient, kind, n_owned, dynamic_viscosity, extra_stress):
    """extra_stress = eta_N (L + L^T) (paper eq. 17) for fluid and wall particles, zero for inlet reserves
    (as csph.sph.polymer.total_extra_stress gives them): a reserve row lists only its fluid neighbours, so
    it has no velocity gradient of its own, and the plug it stands for carries no shear."""
    dim = int(np.sqrt(velocity_gradient.shape[1]) + 0.5)
    for i in nb.prange(n_owned):
        if kind[i] != FLUID and kind[i] != WALL:
            for c in range(extra_stress.shape[1]):
                extra_stress[i, c] = 0.0
            continue
        for a in range(dim):
            for b in range(a, dim):
                extra_stress[i, sym_index(dim, a, b)] = dynamic_viscosity * (
                    velocity_gradient[i, a * dim + b] + velocity_gradient[i, b * dim + a])


def momentum_rate(position, velocity, no_slip_velocity, density, pressure, extra_stress, mass, kind, start, index,
                  n_owned, h, box_length, periodic, sound_speed, av_coefficient, av_alpha, av_beta,
                  laplacian_viscosity, body_force, correction, corrected, acceleration):
    """Acceleration of fluid particles (paper eqs. 16 and 31, artificial viscosity with the corrected sign).

    a_i = sum_j m_j (sigma_i / rho_i^2 + sigma_j / rho_j^2) . grad_i W_ij
          - chi sum_j m_j Pi_ij grad_i W_ij + g,
    sigma = -p I + extra_stress. With laplacian_viscosity = eta_N > 0 the solvent viscous force is
    Morris et al. (1997): sum_j m_j 2 eta_N x_ij . grad_i W_ij / (rho_i rho_j (r^2 + 0.01 h^2)) (u_i - u_j),
    wall particles taking their ghost velocity (no slip). Pi_ij = (-alpha c mu_ij + beta mu_ij^2) / rho_bar_ij for
    approaching pairs (u_ij . x_ij < 0), mu_ij = h u_ij . x_ij / (r^2 + (0.1 h)^2).
    Where corrected[i], the stress term uses the corrected gradient A_i^{-1} x_ji W_ij (paper eqs. 22,
    26, 28); viscosity and artificial viscosity keep the plain one (eq. 31).
    """
    period, inverse_period = period_arrays(box_length, periodic)
    dim = position.shape[1]
    no_slip_velocity = _ghost_or_own(kind, no_slip_velocity, velocity)
    # the engine builds its passes from its LoopOptions (csph.sph.pair_rates); this entry picks one per call
    kernel = rate_pass_kernel(RatePass(dim, bool(np.any(periodic)), correction.shape[0] > 0, DIFFUSION_NONE, False,
                                       False, False, True, True, av_coefficient > 0, laplacian_viscosity > 0, False))
    unread_gradient = np.zeros((0, dim * dim))  # read only by viscous_form: split
    kernel(PairFields(position, velocity, no_slip_velocity, density, pressure, mass, kind, np.zeros((0, dim)),
                      extra_stress, unread_gradient, correction, corrected),
           NeighbourRows(start, index, n_owned), KernelSupport(float(h), period, inverse_period),
           PairParameters(0.0, float(sound_speed), float(av_coefficient), float(av_alpha), float(av_beta),
                          float(laplacian_viscosity), np.asarray(body_force, float)),
           PairRates(np.zeros(0), acceleration, unread_gradient))
