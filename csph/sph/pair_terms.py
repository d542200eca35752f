"""The pair terms of the SPH equations, each written once; every pair loop of csph.sph is composed of them.

Conventions (csph.sph.passes): x_ij = x_i - x_j = (dx, dy, dz), dz = 0 in 2D; grad_i W_ij = F x_ij with
F from csph.physics.kernels; V_j = m_j / rho_j; a "gradient vector" g is what stands for V_j grad_i W_ij
in a sum (the plain V_j F x_ij, or V_j A_i^{-1} x_ji W_ij on the corrected branch, paper eq. 24), an "s"
the same per m_j instead of V_j. The functions are inlined into the loops (numba IR inlining), where the
flags they take (`three`, `with_period`, `delta`, ...) are the loop's compile-time constants, so every
branch on them folds away and the loop bodies keep no data-dependent branch.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from csph.physics.kernels import support_gap

pair_term = nb.njit(cache=True, inline="always")


@pair_term
def pair_offset(position, i, j, three, with_period, period, inverse_period):
    """x_ij = x_i - x_j as (dx, dy, dz), dz = 0 in 2D; on periodic axes the nearest image, branch-free:
    dx -= L rint(dx / L) with L = period[d] (0 on open axes, where it changes nothing)."""
    dx = position[i, 0] - position[j, 0]
    dy = position[i, 1] - position[j, 1]
    dz = position[i, 2] - position[j, 2] if three else 0.0
    if with_period:
        dx -= period[0] * np.rint(dx * inverse_period[0])
        dy -= period[1] * np.rint(dy * inverse_period[1])
        if three:
            dz -= period[2] * np.rint(dz * inverse_period[2])
    return dx, dy, dz


@pair_term
def pair_geometry(position, i, j, three, with_period, period, inverse_period, inv_h):
    """x_ij (pair_offset), r^2, q = r / h and t = support_gap(q), the numbers the kernel is evaluated from."""
    dx, dy, dz = pair_offset(position, i, j, three, with_period, period, inverse_period)
    r2 = dx * dx + dy * dy + dz * dz
    q = np.sqrt(r2) * inv_h
    return dx, dy, dz, r2, q, support_gap(q)


@pair_term
def ghost_velocity(no_slip_velocity, j, three):
    """The velocity neighbour j enters the viscous terms and the velocity gradient with: no_slip_velocity
    holds a wall's ghost velocity (paper eq. 35), so that the wall holds no slip, and every other
    particle's own velocity (csph.sph.wall_values writes both)."""
    return no_slip_velocity[j, 0], no_slip_velocity[j, 1], no_slip_velocity[j, 2] if three else 0.0


@pair_term
def continuity_term(dux, duy, duz, gx, gy, gz):
    """(u_i - u_j) . g: the pair's share of -div u in the continuity equation (paper eqs. 15, 25), with the
    particles' own velocities (a wall at rest is impermeable); g = V_j grad_i W_ij, or x_ij where the caller
    takes the plain gradient's V_j F out of the product."""
    return dux * gx + duy * gy + duz * gz


@pair_term
def delta_sph_density_difference(rho_i, rho_j, density_gradient, j, gix, giy, giz, dx, dy, dz, three):
    """rho_j - rho_i - (g_i + g_j) . x_ji / 2 with the renormalised density gradients g (delta-SPH, Antuono
    et al. 2010): the density difference that remains beyond the linear field."""
    proj = (gix + density_gradient[j, 0]) * dx + (giy + density_gradient[j, 1]) * dy
    if three:
        proj += (giz + density_gradient[j, 2]) * dz
    return rho_j - rho_i + 0.5 * proj


@pair_term
def density_diffusion_term(density_difference, fluid_j, volume_f):
    """The pair's share of sum_j V_j psi_ij . grad_i W_ij / 2 (paper eq. 30; psi_ij = 2 (rho_j - rho_i) x_ji
    / r^2 in Molteni & Colagrossi's form, whose 1 / r^2 cancels against x_ij . x_ji), from fluid
    neighbours only (fluid_j = 1): -fluid_j (rho_j - rho_i) V_j F."""
    return -fluid_j * density_difference * volume_f


@pair_term
def add_outer(three, k00, k01, k02, k10, k11, k12, k20, k21, k22, ax, ay, az, bx, by, bz):
    """k + a (x) b: the velocity gradient's pair term (paper eq. 27), a = u_j - u_i, b = g."""
    k00 += ax * bx
    k01 += ax * by
    k10 += ay * bx
    k11 += ay * by
    if three:
        k02 += ax * bz
        k12 += ay * bz
        k20 += az * bx
        k21 += az * by
        k22 += az * bz
    return k00, k01, k02, k10, k11, k12, k20, k21, k22


@pair_term
def pressure_traction(pp, s):
    """-(p_i / rho_i^2 + p_j / rho_j^2) s: the pressure's pair term of the momentum equation (16), pp the
    bracket, s a component of m_j grad_i W_ij (or of its corrected form, eq. 26), or m_j F for the term's
    component along x_ij."""
    return -pp * s


@pair_term
def stress_traction(three, extra_stress, j, inv_rho2_j, pp, sxx_i, syy_i, szz_i, sxy_i, sxz_i, syz_i, sx, sy, sz):
    """(sigma_i / rho_i^2 + sigma_j / rho_j^2) . s with sigma = -p I + extra stress: the pair's term of the
    momentum equation (16/26); the s*_i are particle i's extra stress over rho_i^2, pp = p_i / rho_i^2 +
    p_j / rho_j^2, s the (plain or corrected) kernel gradient times m_j."""
    sxx = sxx_i + extra_stress[j, 0] * inv_rho2_j - pp
    syy = syy_i + extra_stress[j, 1] * inv_rho2_j - pp
    if three:
        szz = szz_i + extra_stress[j, 2] * inv_rho2_j - pp
        sxy = sxy_i + extra_stress[j, 3] * inv_rho2_j
        sxz = sxz_i + extra_stress[j, 4] * inv_rho2_j
        syz = syz_i + extra_stress[j, 5] * inv_rho2_j
        return (sxx * sx + sxy * sy + sxz * sz, sxy * sx + syy * sy + syz * sz, sxz * sx + syz * sy + szz * sz)
    sxy = sxy_i + extra_stress[j, 2] * inv_rho2_j
    return sxx * sx + sxy * sy, sxy * sx + syy * sy, 0.0


@pair_term
def load_transposed_gradient(velocity_gradient, i, three, scale):
    """scale L_i^T row-major, as 9 numbers (the last five are 0 in 2D): (L^T)_ab = L_ba = du_b/dx_a."""
    if three:
        return (scale * velocity_gradient[i, 0], scale * velocity_gradient[i, 3], scale * velocity_gradient[i, 6],
                scale * velocity_gradient[i, 1], scale * velocity_gradient[i, 4], scale * velocity_gradient[i, 7],
                scale * velocity_gradient[i, 2], scale * velocity_gradient[i, 5], scale * velocity_gradient[i, 8])
    return (scale * velocity_gradient[i, 0], scale * velocity_gradient[i, 2], 0.0, scale * velocity_gradient[i, 1],
            scale * velocity_gradient[i, 3], 0.0, 0.0, 0.0, 0.0)


@pair_term
def transpose_viscosity_traction(three, velocity_gradient, j, eta_j, txx_i, txy_i, txz_i, tyx_i, tyy_i, tyz_i,
                                 tzx_i, tzy_i, tzz_i, sx, sy, sz):
    """(eta L_i^T / rho_i^2 + eta L_j^T / rho_j^2) . s: the pair term of div(eta L^T) in the stress form (the
    viscous_form: split half), the t*_i from load_transposed_gradient, eta_j = eta / rho_j^2 (0 for a wall)."""
    if three:
        return (((txx_i + eta_j * velocity_gradient[j, 0]) * sx + (txy_i + eta_j * velocity_gradient[j, 3]) * sy
                 + (txz_i + eta_j * velocity_gradient[j, 6]) * sz),
                ((tyx_i + eta_j * velocity_gradient[j, 1]) * sx + (tyy_i + eta_j * velocity_gradient[j, 4]) * sy
                 + (tyz_i + eta_j * velocity_gradient[j, 7]) * sz),
                ((tzx_i + eta_j * velocity_gradient[j, 2]) * sx + (tzy_i + eta_j * velocity_gradient[j, 5]) * sy
                 + (tzz_i + eta_j * velocity_gradient[j, 8]) * sz))
    return ((txx_i + eta_j * velocity_gradient[j, 0]) * sx + (txy_i + eta_j * velocity_gradient[j, 2]) * sy,
            (tyx_i + eta_j * velocity_gradient[j, 1]) * sx + (tyy_i + eta_j * velocity_gradient[j, 3]) * sy, 0.0)


@pair_term
def artificial_viscosity_factor(u_dot_x, r2, eps2, av_linear, av_quadratic, rho_i, rho_j):
    """-chi Pi_ij (paper eq. 31, with the corrected sign): the pair's artificial viscosity is this times
    m_j F x_ij. chi Pi_ij = (-chi alpha c h mu' + chi beta h^2 mu'^2) / rho_bar for approaching pairs, mu' =
    min(u_ij . x_ij, 0) / (r^2 + eps^2), eps^2 = 0.01 h^2; av_linear = chi alpha c h, av_quadratic = chi
    beta h^2. The min() makes a receding pair's term zero without a branch."""
    mu = min(u_dot_x, 0.0) / (r2 + eps2)
    return (av_linear * mu - av_quadratic * mu * mu) * 2.0 / (rho_i + rho_j)


@pair_term
def morris_viscosity_factor(two_eta, mass_f, rho_i, rho_j):
    """Morris et al. (1997): the solvent's pair force is this times (u_i - u_j) (a wall neighbour at its
    ghost velocity): 2 eta m_j F / (rho_i rho_j), eta the dynamic viscosity, mass_f = m_j F."""
    return two_eta * mass_f / (rho_i * rho_j)


@pair_term
def load_correction(correction, corrected, i, three):
    """(uses the corrected gradient, A_i^{-1} row-major as 9 numbers; the last five are 0 in 2D)."""
    c4 = c5 = c6 = c7 = c8 = 0.0
    if three:
        c4 = correction[i, 4]
        c5 = correction[i, 5]
        c6 = correction[i, 6]
        c7 = correction[i, 7]
        c8 = correction[i, 8]
    return (corrected[i], correction[i, 0], correction[i, 1], correction[i, 2], correction[i, 3], c4, c5, c6, c7,
            c8)


@pair_term
def corrected_vector(three, c0, c1, c2, c3, c4, c5, c6, c7, c8, scale, dx, dy, dz):
    """scale A_i^{-1} x_ji with x_ji = -(dx, dy, dz): the corrected gradient (paper eq. 24) with scale =
    W_ij times V_j (g) or m_j (s)."""
    if three:
        return (-scale * (c0 * dx + c1 * dy + c2 * dz), -scale * (c3 * dx + c4 * dy + c5 * dz),
                -scale * (c6 * dx + c7 * dy + c8 * dz))
    return -scale * (c0 * dx + c1 * dy), -scale * (c2 * dx + c3 * dy), 0.0


@pair_term
def add_renormalisation(three, f, dx, dy, dz, density_difference, m00, m01, m02, m11, m12, m22, b0, b1, b2):
    """The pair's terms of delta-SPH's renormalised density gradient (csph.sph.density_gradient):
    M += V_j (-F) x (x) x and b += V_j (rho_j - rho_i) F x with f = V_j F (0 for a wall), x = x_ij, or
    x = x_ji with density_difference = rho_i - rho_j (products of two components keep their sign)."""
    fx = f * dx
    fy = f * dy
    m00 -= fx * dx
    m01 -= fx * dy
    m11 -= fy * dy
    b0 += density_difference * fx
    b1 += density_difference * fy
    if three:
        m02 -= fx * dz
        m12 -= fy * dz
        m22 -= f * dz * dz
        b2 += density_difference * f * dz
    return m00, m01, m02, m11, m12, m22, b0, b1, b2


@pair_term
def store_gradient(velocity_gradient, i, three, k00, k01, k02, k10, k11, k12, k20, k21, k22):
    """Write du_a/dx_b row-major into velocity_gradient[i] (the first four in 2D)."""
    if three:
        velocity_gradient[i, 0] = k00
        velocity_gradient[i, 1] = k01
        velocity_gradient[i, 2] = k02
        velocity_gradient[i, 3] = k10
        velocity_gradient[i, 4] = k11
        velocity_gradient[i, 5] = k12
        velocity_gradient[i, 6] = k20
        velocity_gradient[i, 7] = k21
        velocity_gradient[i, 8] = k22
    else:
        velocity_gradient[i, 0] = k00
        velocity_gradient[i, 1] = k01
        velocity_gradient[i, 2] = k10
        velocity_gradient[i, 3] = k11
