"""The rates loop: velocity gradient (paper eq. 27), density rate (15, 25 with diffusion 30) and momentum
(16, 22, 26, 28, 31), composed of the pair terms of csph.sph.pair_terms and compiled per pass.

A run uses it in one of two ways (`LoopOptions.fused`):
- one pass for every rate, when the momentum reads only the state at the start of the evaluation: the
  solvent viscosity in Morris's Laplacian form (or none) and, in viscoelastic runs, the current polymer
  stress (its rate is computed after the loop from the velocity gradient the loop returns). Only fluid
  rows are computed: wall rows get zero rates and no velocity gradient, which nothing reads then;
- two passes, when the solvent's stress form (viscous_form: stress, paper eq. 17) or the split form
  (Morris's Laplacian plus div(eta L^T)) needs this evaluation's velocity gradient in the momentum: the
  gradient pass (velocity gradient of fluid and wall rows, density rate of fluid rows), then the momentum
  pass with that gradient's extra stress.

Each pass is the same loop with the work it does not need removed at compile time (closure constants:
numba caches each variant on disk under its own key). The loop body has no data-dependent branches: the
kernel is clamped with max(2 - q, 0), the artificial viscosity with min(u_ij . x_ij, 0), the minimum image
is dx -= L rint(dx / L) with L = 0 on open axes, walls and fluid are told apart by 0/1 weights, so LLVM
vectorises the loop. Floating-point reassociation is allowed (`reassoc`, `contract`): it only reorders
sums. NaN and infinity keep their IEEE meaning, so the blow-up checks still see them.

A fluid row lists fluid, wall and inlet-reserve neighbours. Walls and reserves enter with their own velocity in continuity and the artificial viscosity
(impermeability) and with their ghost velocity in the viscous term and the velocity gradient (no slip).
On the corrected branch (KGC / CSPH), fluid particles use A_i^{-1} x_ji W_ij in the velocity gradient,
continuity and the stress term; diffusion, artificial and Morris viscosity keep the plain gradient.

The loop takes its arrays in named groups: `PairFields` (the particle state it reads), `NeighbourRows`
(the list and how many rows to visit) and `KernelSupport` (h and the minimum image's periods), both of
csph.sph.groups, `PairParameters` (the other numbers of the case) and `PairRates` (what it writes). A field
a pass does not read may be any array of its type (an empty one).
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
    kernel_value_of,
)
from csph.sph.compile import FASTMATH
from csph.sph.groups import KernelSupport, NeighbourRows  # noqa: F401  (re-exported)
from csph.sph.kinds import FLUID, WALL
from csph.sph.loop_options import (
    DIFFUSION_DELTA,
    DIFFUSION_NONE,
    VISCOSITY_MORRIS,
    VISCOSITY_SPLIT,
    LoopOptions,
)
from csph.sph.pair_terms import (
    add_outer,
    artificial_viscosity_factor,
    continuity_term,
    corrected_vector,
    delta_sph_density_difference,
    density_diffusion_term,
    ghost_velocity,
    load_correction,
    load_transposed_gradient,
    morris_viscosity_factor,
    pair_geometry,
    pressure_traction,
    store_gradient,
    stress_traction,
    transpose_viscosity_traction,
)


class PairFields(NamedTuple):
    """The particle state the loop reads (rows: owned particles, then halo copies)."""

    position: np.ndarray  # (n, dim)
    velocity: np.ndarray  # (n, dim)
    no_slip_velocity: np.ndarray  # (n, dim): walls' ghost velocity (eq. 35), the others' own velocity
    density: np.ndarray
    pressure: np.ndarray
    mass: np.ndarray
    kind: np.ndarray
    density_gradient: np.ndarray  # (n, dim), delta-SPH only
    extra_stress: np.ndarray  # (n, 3 or 6), with polymer stress or in the momentum pass
    velocity_gradient: np.ndarray  # (n, dim^2), read by the split form's momentum pass
    correction: np.ndarray  # (n, dim^2) A_i^{-1}, corrected gradient only
    corrected: np.ndarray  # (n,) bool: the particle uses it


class PairParameters(NamedTuple):
    """The case's numbers the pair terms use."""

    diffusion_coefficient: float
    sound_speed: float
    av_coefficient: float
    av_alpha: float
    av_beta: float
    viscosity: float  # the solvent's dynamic viscosity in the Morris and split terms
    body_force: np.ndarray


class PairRates(NamedTuple):
    """What the loop writes for its rows (zero where a pass computes nothing for a row)."""

    density_rate: np.ndarray
    acceleration: np.ndarray
    velocity_gradient: np.ndarray


class RatePass(NamedTuple):
    """The work of one pass of the loop, derived from LoopOptions (fused_rates_kernel, gradient_pass_kernel,
    momentum_pass_kernel): its compile-time constants."""

    dim: int
    periodic: bool
    corrected_gradient: bool
    diffusion_form: int  # DIFFUSION_NONE also where the pass computes no density rate
    density_rate: bool
    velocity_gradient: bool
    wall_rows: bool  # wall rows get their velocity gradient too (the stress form reads it)
    momentum: bool
    extra_stress: bool
    artificial_viscosity: bool
    morris_viscosity: bool
    transpose_viscosity: bool
    pressure: bool = True  # the pressure traction (off in the viscous operator of csph.sph.viscous_operator)


def fused_rates_kernel(options: LoopOptions):
    """Every rate in one pass (options.fused): density rate, momentum and, with polymer stress, the
    velocity gradient, of fluid rows."""
    if not options.check().fused:
        raise ValueError("the stress and split viscous forms need the velocity gradient before the momentum")
    return rate_pass_kernel(RatePass(
        options.dim, options.periodic, options.corrected_gradient, options.diffusion_form, True, options.polymer,
        False, True, options.polymer, options.artificial_viscosity, options.viscosity == VISCOSITY_MORRIS, False))


def gradient_pass_kernel(options: LoopOptions):
    """The first of two passes: velocity gradient of fluid and wall rows, density rate of fluid rows."""
    options.check()
    return rate_pass_kernel(RatePass(options.dim, options.periodic, options.corrected_gradient,
                                     options.diffusion_form, True, True, True, False, False, False, False, False))


def momentum_pass_kernel(options: LoopOptions):
    """The second of two passes: momentum with the extra stress (and the split form's div(eta L^T))."""
    options.check()
    return rate_pass_kernel(RatePass(
        options.dim, options.periodic, options.corrected_gradient, DIFFUSION_NONE, False, False, False, True, True,
        options.artificial_viscosity, options.viscosity in (VISCOSITY_MORRIS, VISCOSITY_SPLIT),
        options.viscosity == VISCOSITY_SPLIT))


@functools.lru_cache(maxsize=None)
def rate_pass_kernel(work: RatePass):
    """The loop compiled for one pass; called as kernel(fields, neighbours, support, parameters, rates)."""
    if work.dim not in (2, 3):
        raise ValueError(f"dimension must be 2 or 3, not {work.dim}")
    dim = work.dim
    three = dim == 3
    with_period = bool(work.periodic)
    kgc = bool(work.corrected_gradient)
    with_density = bool(work.density_rate)
    diffuse = with_density and work.diffusion_form != DIFFUSION_NONE
    delta = diffuse and work.diffusion_form == DIFFUSION_DELTA
    gradient = bool(work.velocity_gradient)
    wall_rows = gradient and bool(work.wall_rows)
    with_momentum = bool(work.momentum)
    with_stress = with_momentum and bool(work.extra_stress)
    with_av = with_momentum and bool(work.artificial_viscosity)
    with_viscosity = with_momentum and bool(work.morris_viscosity)
    with_transpose = with_momentum and bool(work.transpose_viscosity)
    with_pressure = with_momentum and bool(work.pressure)

    @nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
    def rate_pass(fields, neighbours, support, parameters, rates):
        position = fields.position
        velocity = fields.velocity
        no_slip_velocity = fields.no_slip_velocity
        density = fields.density
        pressure = fields.pressure
        mass = fields.mass
        kind = fields.kind
        density_gradient = fields.density_gradient
        extra_stress = fields.extra_stress
        velocity_gradient_in = fields.velocity_gradient
        correction = fields.correction
        corrected = fields.corrected
        start = neighbours.start
        index = neighbours.index
        h = support.h
        period = support.period
        inverse_period = support.inverse_period
        viscosity = parameters.viscosity
        body_force = parameters.body_force
        density_rate = rates.density_rate
        acceleration = rates.acceleration
        velocity_gradient = rates.velocity_gradient
        w0 = kernel_factor(dim, h)
        f_scale = gradient_scale(w0, h)
        inv_h = 1.0 / h
        eps2 = 0.01 * h * h
        two_zeta_hc = 2.0 * parameters.diffusion_coefficient * h * parameters.sound_speed
        two_eta = 2.0 * viscosity
        av_linear = parameters.av_coefficient * parameters.av_alpha * parameters.sound_speed * h
        av_quadratic = parameters.av_coefficient * parameters.av_beta * h * h
        for i in nb.prange(neighbours.rows):
            ki = kind[i]
            # a pass that visits only fluid rows knows at compile time that the row is fluid
            fluid_i = True
            skip = ki != FLUID
            if wall_rows:
                fluid_i = ki == FLUID
                skip = not fluid_i and ki != WALL
            if skip or (with_density and not fluid_i):
                if with_density:
                    density_rate[i] = 0.0
                if with_momentum:
                    for d in range(dim):
                        acceleration[i, d] = 0.0
            if skip:
                if gradient:
                    for a in range(dim * dim):
                        velocity_gradient[i, a] = 0.0
                continue
            use_correction = False
            c0 = c1 = c2 = c3 = c4 = c5 = c6 = c7 = c8 = 0.0
            if kgc and fluid_i:
                use_correction, c0, c1, c2, c3, c4, c5, c6, c7, c8 = load_correction(correction, corrected, i, three)
            # own velocity (continuity, artificial viscosity) and the one the gradient and the viscous term
            # see (a wall row's ghost velocity)
            uix = velocity[i, 0]
            uiy = velocity[i, 1]
            uiz = velocity[i, 2] if three else 0.0
            vix, viy, viz = uix, uiy, uiz
            if wall_rows:
                vix, viy, viz = ghost_velocity(no_slip_velocity, i, three)
            rho_i = density[i]
            inv_rho2_i = 1.0 / (rho_i * rho_i)
            p_i = pressure[i] * inv_rho2_i if with_pressure else 0.0
            sxx_i = syy_i = szz_i = sxy_i = sxz_i = syz_i = 0.0
            if with_stress and three:
                sxx_i = extra_stress[i, 0] * inv_rho2_i
                syy_i = extra_stress[i, 1] * inv_rho2_i
                szz_i = extra_stress[i, 2] * inv_rho2_i
                sxy_i = extra_stress[i, 3] * inv_rho2_i
                sxz_i = extra_stress[i, 4] * inv_rho2_i
                syz_i = extra_stress[i, 5] * inv_rho2_i
            elif with_stress:
                sxx_i = extra_stress[i, 0] * inv_rho2_i
                syy_i = extra_stress[i, 1] * inv_rho2_i
                sxy_i = extra_stress[i, 2] * inv_rho2_i
            txx_i = txy_i = txz_i = tyx_i = tyy_i = tyz_i = tzx_i = tzy_i = tzz_i = 0.0
            if with_transpose:
                txx_i, txy_i, txz_i, tyx_i, tyy_i, tyz_i, tzx_i, tzy_i, tzz_i = load_transposed_gradient(
                    velocity_gradient_in, i, three, viscosity * inv_rho2_i)
            gix = giy = giz = 0.0
            if delta and fluid_i:
                gix = density_gradient[i, 0]
                giy = density_gradient[i, 1]
                giz = density_gradient[i, 2] if three else 0.0
            k00 = k01 = k02 = k10 = k11 = k12 = k20 = k21 = k22 = 0.0
            divergence = 0.0
            diffusion = 0.0
            ax = ay = az = 0.0
            for s in range(start[i], start[i + 1]):
                j = index[s]
                dx, dy, dz, r2, q, t = pair_geometry(position, i, j, three, with_period, period, inverse_period, inv_h)
                m_j = mass[j]
                rho_j = density[j]
                mass_f = m_j * gradient_factor_of(t, f_scale)  # m_j F(r): m_j grad_i W_ij = mass_f x_ij
                volume_f = mass_f / rho_j  # V_j F(r)
                # g = V_j grad_i W_ij and s = m_j grad_i W_ij, or V_j and m_j A_i^{-1} x_ji W_ij when corrected
                gx = volume_f * dx
                gy = volume_f * dy
                gz = volume_f * dz
                sx = mass_f * dx
                sy = mass_f * dy
                sz = mass_f * dz
                if kgc:
                    if use_correction:
                        sx, sy, sz = corrected_vector(three, c0, c1, c2, c3, c4, c5, c6, c7, c8,
                                                      m_j * kernel_value_of(t, q, w0), dx, dy, dz)
                        gx = sx / rho_j
                        gy = sy / rho_j
                        gz = sz / rho_j
                # fluid rows list inlet reserves too (the plug behind the exit); diffusion and the split form's
                # L_j^T take fluid neighbours only
                fluid_j = 1.0 if kind[j] == FLUID else 0.0
                dux = uix - velocity[j, 0]
                duy = uiy - velocity[j, 1]
                duz = uiz - velocity[j, 2] if three else 0.0
                if gradient or with_viscosity:
                    vjx, vjy, vjz = ghost_velocity(no_slip_velocity, j, three)
                if gradient:
                    k00, k01, k02, k10, k11, k12, k20, k21, k22 = add_outer(
                        three, k00, k01, k02, k10, k11, k12, k20, k21, k22, vjx - vix, vjy - viy, vjz - viz, gx, gy,
                        gz)
                # u_ij . x_ij: the plain gradient's continuity term over V_j F, and the artificial viscosity's
                u_dot_x = continuity_term(dux, duy, duz, dx, dy, dz)
                if with_density and fluid_i:
                    if kgc:
                        divergence += continuity_term(dux, duy, duz, gx, gy, gz)
                    else:
                        divergence += volume_f * u_dot_x
                    if diffuse:
                        difference = rho_j - rho_i
                        if delta:
                            difference = delta_sph_density_difference(rho_i, rho_j, density_gradient, j, gix, giy,
                                                                      giz, dx, dy, dz, three)
                        diffusion += density_diffusion_term(difference, fluid_j, volume_f)
                if with_momentum:
                    inv_rho2_j = 1.0 / (rho_j * rho_j)
                    pp = p_i + pressure[j] * inv_rho2_j if with_pressure else 0.0
                    # the terms along x_ij add up in `along` (times m_j F), the rest in t
                    along = 0.0
                    tx = ty = tz = 0.0
                    if with_stress:
                        tx, ty, tz = stress_traction(three, extra_stress, j, inv_rho2_j, pp, sxx_i, syy_i, szz_i,
                                                     sxy_i, sxz_i, syz_i, sx, sy, sz)
                    elif kgc and with_pressure:
                        tx = pressure_traction(pp, sx)
                        ty = pressure_traction(pp, sy)
                        tz = pressure_traction(pp, sz)
                    elif with_pressure:
                        along = pressure_traction(pp, 1.0)
                    if with_transpose:
                        # a wall neighbour adds no L_j^T: at a no-slip wall L^T . n = grad(u . n) is zero, and
                        # the walls' rows hold only their fluid neighbours, so their gradient is not the wall's
                        ex, ey, ez = transpose_viscosity_traction(
                            three, velocity_gradient_in, j, fluid_j * viscosity * inv_rho2_j, txx_i, txy_i,
                            txz_i, tyx_i, tyy_i, tyz_i, tzx_i, tzy_i, tzz_i, sx, sy, sz)
                        tx += ex
                        ty += ey
                        tz += ez
                    if with_av:
                        along += artificial_viscosity_factor(u_dot_x, r2, eps2, av_linear, av_quadratic, rho_i, rho_j)
                    along *= mass_f
                    tx += along * dx
                    ty += along * dy
                    tz += along * dz
                    if with_viscosity:
                        coef = morris_viscosity_factor(two_eta, mass_f, rho_i, rho_j)
                        tx += coef * (vix - vjx)
                        ty += coef * (viy - vjy)
                        tz += coef * (viz - vjz)
                    ax += tx
                    ay += ty
                    if three:
                        az += tz
            if gradient:
                store_gradient(velocity_gradient, i, three, k00, k01, k02, k10, k11, k12, k20, k21, k22)
            if with_density and fluid_i:
                density_rate[i] = rho_i * divergence + two_zeta_hc * diffusion
            if with_momentum:
                acceleration[i, 0] = ax + body_force[0]
                acceleration[i, 1] = ay + body_force[1]
                if three:
                    acceleration[i, 2] = az + body_force[2]

    return rate_pass
