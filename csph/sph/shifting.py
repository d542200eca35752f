"""Fickian particle shifting (Lind et al. 2012; Skillen et al. 2013; Sun et al. 2017).

Weakly compressible SPH moves particles with the flow, and in shear and near stagnation points
they gather into streaks and clumps; the noisy kernel sums that follow dissipate energy that the
physics keeps (a Taylor-Green vortex then decays several times too fast). Shifting moves each
fluid particle a little down the gradient of the particle concentration after every step:

    delta_r_i = -D grad C_i,  grad C_i = sum_j V_j (1 + R (W_ij / W(d0))^4) grad_i W_ij,
    D = A h U dt,

with U the largest fluid speed of the step (Sun et al.'s CFL Ma (2h)^2 scaling, written with dt),
R = 0.2 the anti-clumping term of Monaghan (2000) and the shift capped at `max_shift`. Wall
particles count in C, so fluid is not pushed into walls. A particle with a truncated kernel
support (position divergence -sum_j V_j x_ij . grad_i W_ij below dim - 0.5, Lind et al.'s free-
surface test) is not shifted: at a free surface C falls off outwards and shifting would push the
surface out. Velocity and density are not re-interpolated to the new positions (the shifts are a
small fraction of a spacing each step; Sun et al. 2017 likewise neglect the ALE terms).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from csph.physics.kernels import kernel_factor
from csph.sph.compile import FASTMATH
from csph.sph.kinds import FLUID


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def shifting_displacement(position, density, mass, kind, start, index, n_owned, h, spacing, period, inverse_period,
                          diffusivity, anticlumping, max_shift, shift):
    """shift_i = -diffusivity grad C_i for interior fluid particles (zero elsewhere), |shift| <= max_shift."""
    dim = position.shape[1]
    three = dim == 3
    w0 = kernel_factor(dim, h)
    f_scale = -10.0 * w0 / (h * h)
    inv_h = 1.0 / h
    q0 = spacing / h
    w_d0 = w0 * (2.0 - q0) ** 4 * (2.0 * q0 + 1.0)
    inv_w_d0 = 1.0 / w_d0
    surface_divergence = dim - 0.5
    for i in nb.prange(n_owned):
        for d in range(dim):
            shift[i, d] = 0.0
        if kind[i] != FLUID:
            continue
        gx = 0.0
        gy = 0.0
        gz = 0.0
        divergence = 0.0
        for s in range(start[i], start[i + 1]):
            j = index[s]
            dx = position[i, 0] - position[j, 0]
            dx -= period[0] * np.rint(dx * inverse_period[0])
            dy = position[i, 1] - position[j, 1]
            dy -= period[1] * np.rint(dy * inverse_period[1])
            dz = 0.0
            if three:
                dz = position[i, 2] - position[j, 2]
                dz -= period[2] * np.rint(dz * inverse_period[2])
            r2 = dx * dx + dy * dy + dz * dz
            q = np.sqrt(r2) * inv_h
            t = max(2.0 - q, 0.0)
            volume = mass[j] / density[j]
            f = f_scale * t * t * t * volume  # V_j F(r)
            w = w0 * t * t * t * t * (2.0 * q + 1.0) * inv_w_d0
            weight = f * (1.0 + anticlumping * w * w * w * w)
            gx += weight * dx
            gy += weight * dy
            gz += weight * dz
            divergence -= f * r2
        if divergence < surface_divergence:
            continue
        sx = -diffusivity * gx
        sy = -diffusivity * gy
        sz = -diffusivity * gz
        length = np.sqrt(sx * sx + sy * sy + sz * sz)
        scale = 1.0 if length <= max_shift else max_shift / length
        shift[i, 0] = sx * scale
        shift[i, 1] = sy * scale
        if three:
            shift[i, 2] = sz * scale


@nb.njit(cache=True, parallel=True)
def apply_shift(position, shift, kind, n_owned, lower, box_length, periodic):
    dim = position.shape[1]
    for i in nb.prange(n_owned):
        if kind[i] != FLUID:
            continue
        for d in range(dim):
            x = position[i, d] + shift[i, d]
            if periodic[d]:
                x = lower[d] + (x - lower[d]) % box_length[d]
            position[i, d] = x


@nb.njit(cache=True)
def largest_norm(shift, kind, n_owned):
    """Largest |shift| of a fluid particle (serial, no allocation)."""
    dim = shift.shape[1]
    worst = 0.0
    for i in range(n_owned):
        if kind[i] != FLUID:
            continue
        r2 = 0.0
        for d in range(dim):
            r2 += shift[i, d] * shift[i, d]
        worst = max(worst, r2)
    return math.sqrt(worst)
