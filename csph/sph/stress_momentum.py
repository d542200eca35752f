"""Momentum with an extra stress (paper eqs. 16, 22, 26, 28, 31), compiled per option set.

The loop of `csph.sph.passes.momentum_rate`, written branch-free like `csph.sph.fluid_rates`
(clamped kernel, min(u.x, 0) artificial viscosity, rint minimum image) and specialised on the
dimension, the corrected gradient, the artificial and Morris viscosities and periodicity, so that
the compiler vectorises it. Neighbour lists never hold inlet-reserve particles, so every neighbour
is fluid or wall.
"""

from __future__ import annotations

import functools

import numba as nb
import numpy as np

from csph.sph.compile import FASTMATH
from csph.sph.kinds import FLUID, WALL
from csph.sph.pair_geometry import (
    corrected_vector,
    load_correction,
    pair_offset,
    stress_traction,
)


@functools.lru_cache(maxsize=None)
def stress_momentum_kernel(dim: int, corrected_gradient: bool, artificial_viscosity: bool, laplacian_viscosity: bool,
                           periodic: bool, transpose_viscosity: bool = False):
    """Signature: (position, velocity, no_slip_velocity, density, pressure, extra_stress, velocity_gradient, mass,
    kind, start, index, n_owned, h, period, inverse_period, sound_speed, av_coefficient, av_alpha, av_beta,
    viscosity, body_force, correction, corrected, acceleration).

    `transpose_viscosity` (viscous_form: split) adds the divergence of viscosity L^T in the stress form,
    sum_j (eta L_i^T / rho_i^2 + eta L_j^T / rho_j^2) . S_ij, to Morris's Laplacian (which discretises
    div(eta L)): together they carry the free surface's zero-traction condition through the truncated
    sums, as the stress form does, while the Laplacian keeps damping the odd-even velocity mode that the
    stress form's nested first derivatives leave alone. velocity_gradient is read only then, and only
    for fluid particles."""
    if dim not in (2, 3):
        raise ValueError(f"dimension must be 2 or 3, not {dim}")
    three = dim == 3
    kgc = bool(corrected_gradient)
    with_av = bool(artificial_viscosity)
    with_viscosity = bool(laplacian_viscosity)
    with_transpose = bool(transpose_viscosity)
    with_period = bool(periodic)
    w0_numerator = 21.0 / (256.0 * np.pi) if three else 7.0 / (64.0 * np.pi)

    @nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
    def stress_momentum(position, velocity, no_slip_velocity, density, pressure, extra_stress, velocity_gradient, mass,
                        kind, start, index, n_owned, h, period, inverse_period, sound_speed, av_coefficient, av_alpha,
                        av_beta, viscosity, body_force, correction, corrected, acceleration):
        w0 = w0_numerator / (h * h * h) if three else w0_numerator / (h * h)
        f_scale = -10.0 * w0 / (h * h)
        inv_h = 1.0 / h
        eps2 = 0.01 * h * h
        two_eta = 2.0 * viscosity
        av_linear = av_coefficient * av_alpha * sound_speed * h
        av_quadratic = av_coefficient * av_beta * h * h
        for i in nb.prange(n_owned):
            if kind[i] != FLUID:
                for d in range(dim):
                    acceleration[i, d] = 0.0
                continue
            rho_i = density[i]
            inv_rho2_i = 1.0 / (rho_i * rho_i)
            p_i = pressure[i] * inv_rho2_i
            sxx_i = extra_stress[i, 0] * inv_rho2_i
            syy_i = extra_stress[i, 1] * inv_rho2_i
            if three:
                szz_i = extra_stress[i, 2] * inv_rho2_i
                sxy_i = extra_stress[i, 3] * inv_rho2_i
                sxz_i = extra_stress[i, 4] * inv_rho2_i
                syz_i = extra_stress[i, 5] * inv_rho2_i
            else:
                szz_i = 0.0
                sxy_i = extra_stress[i, 2] * inv_rho2_i
                sxz_i = 0.0
                syz_i = 0.0
            # eta L_i^T / rho_i^2, row-major: (L^T)_ab = L_ba = du_b/dx_a
            txx_i = txy_i = txz_i = tyx_i = tyy_i = tyz_i = tzx_i = tzy_i = tzz_i = 0.0
            if with_transpose:
                eta_i = viscosity * inv_rho2_i
                if three:
                    txx_i = eta_i * velocity_gradient[i, 0]
                    txy_i = eta_i * velocity_gradient[i, 3]
                    txz_i = eta_i * velocity_gradient[i, 6]
                    tyx_i = eta_i * velocity_gradient[i, 1]
                    tyy_i = eta_i * velocity_gradient[i, 4]
                    tyz_i = eta_i * velocity_gradient[i, 7]
                    tzx_i = eta_i * velocity_gradient[i, 2]
                    tzy_i = eta_i * velocity_gradient[i, 5]
                    tzz_i = eta_i * velocity_gradient[i, 8]
                else:
                    txx_i = eta_i * velocity_gradient[i, 0]
                    txy_i = eta_i * velocity_gradient[i, 2]
                    tyx_i = eta_i * velocity_gradient[i, 1]
                    tyy_i = eta_i * velocity_gradient[i, 3]
            use_correction = False
            c0 = c1 = c2 = c3 = c4 = c5 = c6 = c7 = c8 = 0.0
            if kgc:
                use_correction, c0, c1, c2, c3, c4, c5, c6, c7, c8 = load_correction(correction, corrected, i, three)
            uix = velocity[i, 0]
            uiy = velocity[i, 1]
            uiz = velocity[i, 2] if three else 0.0
            ax = 0.0
            ay = 0.0
            az = 0.0
            for s in range(start[i], start[i + 1]):
                j = index[s]
                dx, dy, dz = pair_offset(position, i, j, three, with_period, period, inverse_period)
                r2 = dx * dx + dy * dy + dz * dz
                q = np.sqrt(r2) * inv_h
                t = max(2.0 - q, 0.0)
                mass_f = mass[j] * (f_scale * t * t * t)  # m_j F(r): m_j grad_i W_ij = mass_f x_ij
                # S_ij: the plain m_j grad_i W_ij, or m_j A_i^{-1} x_ji W_ij on the corrected branch
                sx = mass_f * dx
                sy = mass_f * dy
                sz = mass_f * dz
                if kgc:
                    if use_correction:
                        sx, sy, sz = corrected_vector(three, c0, c1, c2, c3, c4, c5, c6, c7, c8,
                                                      mass[j] * w0 * t * t * t * t * (2.0 * q + 1.0), dx, dy, dz)
                rho_j = density[j]
                inv_rho2_j = 1.0 / (rho_j * rho_j)
                pp = p_i + pressure[j] * inv_rho2_j
                tx, ty, tz = stress_traction(three, extra_stress, j, inv_rho2_j, pp, sxx_i, syy_i, szz_i, sxy_i,
                                             sxz_i, syz_i, sx, sy, sz)
                ax += tx
                ay += ty
                az += tz
                if with_transpose:
                    # a wall neighbour adds no L_j^T: at a no-slip wall L^T . n = grad(u . n) is zero, and the
                    # walls' rows hold only their fluid neighbours, so their gradient is not the wall's
                    eta_j = viscosity * inv_rho2_j if kind[j] == FLUID else 0.0
                    if three:
                        ax += ((txx_i + eta_j * velocity_gradient[j, 0]) * sx + (txy_i + eta_j * velocity_gradient[j, 3]) * sy
                               + (txz_i + eta_j * velocity_gradient[j, 6]) * sz)
                        ay += ((tyx_i + eta_j * velocity_gradient[j, 1]) * sx + (tyy_i + eta_j * velocity_gradient[j, 4]) * sy
                               + (tyz_i + eta_j * velocity_gradient[j, 7]) * sz)
                        az += ((tzx_i + eta_j * velocity_gradient[j, 2]) * sx + (tzy_i + eta_j * velocity_gradient[j, 5]) * sy
                               + (tzz_i + eta_j * velocity_gradient[j, 8]) * sz)
                    else:
                        ax += (txx_i + eta_j * velocity_gradient[j, 0]) * sx + (txy_i + eta_j * velocity_gradient[j, 2]) * sy
                        ay += (tyx_i + eta_j * velocity_gradient[j, 1]) * sx + (tyy_i + eta_j * velocity_gradient[j, 3]) * sy
                dux = uix - velocity[j, 0]
                duy = uiy - velocity[j, 1]
                duz = uiz - velocity[j, 2] if three else 0.0
                if with_av:
                    mu = min(dux * dx + duy * dy + duz * dz, 0.0) / (r2 + eps2)
                    along = (av_linear * mu - av_quadratic * mu * mu) * 2.0 / (rho_i + rho_j) * mass_f
                    ax += along * dx
                    ay += along * dy
                    if three:
                        az += along * dz
                if with_viscosity:
                    # Morris et al. (1997); a wall neighbour enters with its ghost velocity (no slip)
                    wall = 1.0 if kind[j] == WALL else 0.0
                    coef = two_eta * mass_f / (rho_i * rho_j)
                    ax += coef * (dux - wall * (no_slip_velocity[j, 0] - velocity[j, 0]))
                    ay += coef * (duy - wall * (no_slip_velocity[j, 1] - velocity[j, 1]))
                    if three:
                        az += coef * (duz - wall * (no_slip_velocity[j, 2] - velocity[j, 2]))
            acceleration[i, 0] = ax + body_force[0]
            acceleration[i, 1] = ay + body_force[1]
            if three:
                acceleration[i, 2] = az + body_force[2]

    return stress_momentum
