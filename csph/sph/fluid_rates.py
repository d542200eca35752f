"""The fused Newtonian pair loop: density rate and acceleration of fluid particles in one pass.

When the solvent viscosity takes Morris's Laplacian form, no velocity gradient is needed and
continuity (paper eq. 15), density diffusion (30), pressure gradient (16), viscosity and
artificial viscosity (31) all depend only on the state at the start of the evaluation, so one
traversal of the neighbour list gives both rates. It computes exactly what
`passes.velocity_gradient_and_density_rate` (density part) and `passes.momentum_rate` (with a
zero extra stress) compute; tests/test_passes.py checks it against the all-pairs references.

Speed comes from three things (measured in the issue-2 note, 3D box of 150,616 particles):
- one traversal instead of two;
- the loop body has no data-dependent branches: the kernel is clamped with max(2 - q, 0),
  the artificial viscosity with min(u_ij . x_ij, 0), the minimum image is
  dx -= L rint(dx / L) with L = 0 on open axes, so LLVM vectorises the loop;
- the options that change the loop (dimension, diffusion form, viscous and artificial terms,
  periodicity) are compile-time constants of a kernel built for each combination a case uses
  (closure constants; numba caches each variant on disk under its own key).
Floating-point reassociation is allowed (`reassoc`, `contract`): it only reorders sums. NaN and
infinity keep their IEEE meaning, so the blow-up checks still see them.

Inlet-reserve particles are never in the neighbour list (csph.sph.neighbours), so every neighbour
is fluid or wall. Walls enter with their own velocity in continuity and the artificial viscosity
(impermeability) and with their ghost velocity in the viscous term (no slip).
"""

from __future__ import annotations

import functools

import numba as nb
import numpy as np

from csph.sph.compile import FASTMATH
from csph.sph.kinds import FLUID
from csph.sph.pair_geometry import pair_offset
from csph.sph.passes import DIFFUSION_DELTA, DIFFUSION_NONE


@functools.lru_cache(maxsize=None)
def fluid_rates_kernel(dim: int, diffusion_form: int, artificial_viscosity: bool, laplacian_viscosity: bool,
                       periodic: bool):
    """The fused loop compiled for one combination of options (see the module docstring).

    The returned function has the signature
    (position, velocity, no_slip_velocity, density, pressure, mass, kind, density_gradient, start, index,
    n_owned, h, period, inverse_period, diffusion_coefficient, sound_speed, av_coefficient, av_alpha,
    av_beta, viscosity, body_force, density_rate, acceleration) and writes the last two for the first
    n_owned particles (zero for non-fluid ones).
    """
    if dim not in (2, 3):
        raise ValueError(f"dimension must be 2 or 3, not {dim}")
    three = dim == 3
    diffuse = diffusion_form != DIFFUSION_NONE
    delta = diffusion_form == DIFFUSION_DELTA
    with_av = bool(artificial_viscosity)
    with_viscosity = bool(laplacian_viscosity)
    with_period = bool(periodic)
    # Wendland quintic: w0 = 7 / (64 pi h^2) in 2D, 21 / (256 pi h^3) in 3D (csph.physics.kernels)
    w0_numerator = 21.0 / (256.0 * np.pi) if three else 7.0 / (64.0 * np.pi)

    @nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
    def fluid_rates(position, velocity, no_slip_velocity, density, pressure, mass, kind, density_gradient,
                    start, index, n_owned, h, period, inverse_period, diffusion_coefficient, sound_speed,
                    av_coefficient, av_alpha, av_beta, viscosity, body_force, density_rate, acceleration):
        w0 = w0_numerator / (h * h * h) if three else w0_numerator / (h * h)
        # grad_i W_ij = x_ij F, F = -10 w0 / h^2 (2 - q)^3
        f_scale = -10.0 * w0 / (h * h)
        inv_h = 1.0 / h
        eps2 = 0.01 * h * h
        two_zeta_hc = 2.0 * diffusion_coefficient * h * sound_speed
        two_eta = 2.0 * viscosity
        # chi Pi_ij = (-chi alpha c h mu' + chi beta h^2 mu'^2) / rho_bar, mu' = min(u_ij . x_ij, 0) / (r^2 + eps^2)
        av_linear = av_coefficient * av_alpha * sound_speed * h
        av_quadratic = av_coefficient * av_beta * h * h
        for i in nb.prange(n_owned):
            if kind[i] != FLUID:
                density_rate[i] = 0.0
                for d in range(dim):
                    acceleration[i, d] = 0.0
                continue
            uix = velocity[i, 0]
            uiy = velocity[i, 1]
            uiz = velocity[i, 2] if three else 0.0
            rho_i = density[i]
            p_over_rho2_i = pressure[i] / (rho_i * rho_i)
            gix = 0.0
            giy = 0.0
            giz = 0.0
            if delta:
                gix = density_gradient[i, 0]
                giy = density_gradient[i, 1]
                giz = density_gradient[i, 2] if three else 0.0
            divergence = 0.0
            diffusion = 0.0
            ax = 0.0
            ay = 0.0
            az = 0.0
            for s in range(start[i], start[i + 1]):
                j = index[s]
                dx, dy, dz = pair_offset(position, i, j, three, with_period, period, inverse_period)
                r2 = dx * dx + dy * dy + dz * dz
                t = max(2.0 - np.sqrt(r2) * inv_h, 0.0)
                rho_j = density[j]
                mass_f = mass[j] * (f_scale * t * t * t)  # m_j F(r); zero beyond the support
                volume_f = mass_f / rho_j  # V_j F(r)
                dux = uix - velocity[j, 0]
                duy = uiy - velocity[j, 1]
                duz = uiz - velocity[j, 2] if three else 0.0
                u_dot_x = dux * dx + duy * dy + duz * dz
                divergence += volume_f * u_dot_x
                if diffuse:
                    drho = rho_j - rho_i
                    if delta:
                        proj = (gix + density_gradient[j, 0]) * dx + (giy + density_gradient[j, 1]) * dy
                        if three:
                            proj += (giz + density_gradient[j, 2]) * dz
                        drho += 0.5 * proj
                    fluid_j = 1.0 if kind[j] == FLUID else 0.0  # no diffusion from walls
                    diffusion -= fluid_j * drho * volume_f
                # pressure and artificial viscosity act along x_ij
                along = -(p_over_rho2_i + pressure[j] / (rho_j * rho_j))
                inv_r2e = 1.0 / (r2 + eps2)  # removed by the compiler when neither term uses it
                if with_av:
                    mu = min(u_dot_x, 0.0) * inv_r2e
                    along += (av_linear * mu - av_quadratic * mu * mu) * 2.0 / (rho_i + rho_j)
                along *= mass_f
                ax += along * dx
                ay += along * dy
                if three:
                    az += along * dz
                if with_viscosity:
                    # Morris et al. (1997), walls through their ghost velocity
                    coef = two_eta * mass_f / (rho_i * rho_j)
                    ax += coef * (uix - no_slip_velocity[j, 0])
                    ay += coef * (uiy - no_slip_velocity[j, 1])
                    if three:
                        az += coef * (uiz - no_slip_velocity[j, 2])
            density_rate[i] = rho_i * divergence + two_zeta_hc * diffusion
            acceleration[i, 0] = ax + body_force[0]
            acceleration[i, 1] = ay + body_force[1]
            if three:
                acceleration[i, 2] = az + body_force[2]

    return fluid_rates
