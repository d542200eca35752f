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
surface out. A confined flow (`free_surface: none`) skips the test: there, a particle with a truncated
support sits in a void inside the fluid, as a clump of particles leaves around itself, and shifting must
close it. By default velocity, density and polymer stress are not re-interpolated to the new
positions (the shifts are a small fraction of a spacing each step; Sun et al. 2017 likewise neglect
the ALE terms). With `correct_fields` they are carried there by the first-order Taylor increment
(shifted_field_increments; Lind et al. 2012, Xenakis et al. 2015): where particles stay long in a
steep stress field, as in the strand behind a cylinder, the neglected increments add up.

The two pair loops take their arrays in the named groups of csph.sph.groups, `Particles` (positions, kinds
and volumes), `NeighbourRows` and `KernelSupport`, and in their own: `ShiftingParameters` and the shift
array for shifting_displacement, `CarriedFields` (the shift and the fields it carries) and `FieldIncrements`
(what it writes) for shifted_field_increments.
"""

from __future__ import annotations

import math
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
from csph.sph.kinds import FLUID
from csph.sph.pair_terms import pair_geometry


class ShiftingParameters(NamedTuple):
    """The numbers of the shift delta_r_i = -D grad C_i."""

    spacing: float  # d0, where the anti-clumping term's W_ij / W(d0) is 1
    diffusivity: float  # D = A h U dt
    anticlumping: float  # R
    max_shift: float
    surface_divergence: float  # a particle below this position divergence is at a free surface (-inf: none)


class CarriedFields(NamedTuple):
    """The shift and the fields carried to the shifted positions (rows: owned particles, then halo copies)."""

    shift: np.ndarray  # (n, dim)
    velocity: np.ndarray  # (n, dim)
    polymer: np.ndarray  # (n, modes, components): tau, or psi under the log-conformation; empty in Newtonian runs


class FieldIncrements(NamedTuple):
    """What shifted_field_increments writes for its rows: delta_r_i . grad(phi)_i of each carried field."""

    velocity: np.ndarray
    density: np.ndarray
    polymer: np.ndarray  # not touched where CarriedFields.polymer is empty


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def shifting_displacement(particles, neighbours, support, parameters, shift):
    """shift_i = -diffusivity grad C_i for interior fluid particles (zero elsewhere), |shift| <= max_shift; a
    particle whose position divergence is below `surface_divergence` counts as at a free surface (dim - 0.5;
    -inf where the case has none). Arguments: Particles, NeighbourRows, KernelSupport, ShiftingParameters and
    the (n, dim) shift it writes."""
    position = particles.position
    density = particles.density
    mass = particles.mass
    kind = particles.kind
    start = neighbours.start
    index = neighbours.index
    h = support.h
    period = support.period
    inverse_period = support.inverse_period
    spacing = parameters.spacing
    diffusivity = parameters.diffusivity
    anticlumping = parameters.anticlumping
    max_shift = parameters.max_shift
    surface_divergence = parameters.surface_divergence
    dim = position.shape[1]
    three = dim == 3
    w0 = kernel_factor(dim, h)
    f_scale = gradient_scale(w0, h)
    inv_h = 1.0 / h
    inv_w_d0 = 1.0 / kernel_value(spacing, h, w0)
    for i in nb.prange(neighbours.rows):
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
            dx, dy, dz, r2, q, t = pair_geometry(position, i, j, three, True, period, inverse_period, inv_h)
            volume = mass[j] / density[j]
            f = gradient_factor_of(t, f_scale) * volume  # V_j F(r)
            w = kernel_value_of(t, q, w0) * inv_w_d0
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


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def shifted_field_increments(particles, neighbours, support, fields, increments):
    """The first-order Taylor increments delta_r_i . grad(phi)_i of velocity, density and the carried polymer
    field (tau, or psi under the log-conformation; an empty array in Newtonian runs) at each shifted particle.
    Arguments: Particles, NeighbourRows, KernelSupport, CarriedFields and the FieldIncrements it writes.

    The gradient is the renormalised one over fluid neighbours only, grad phi_i = L_i^-T sum_j V_j
    (phi_j - phi_i) grad_i W_ij with L_i = sum_j V_j (x_j - x_i) (x) grad_i W_ij, so the increment
    is exact for a linear field even where the support is cut by a wall or a free surface (wall
    particles carry the wall's values, not the fluid's). It is written as e_i . sum_j V_j (phi_j -
    phi_i) grad_i W_ij with e_i = L_i^-1 delta_r_i, one weight per neighbour for all fields. Where
    L_i is near singular (det below 0.1; 1 for a full support) the particle keeps its values."""
    position = particles.position
    density = particles.density
    mass = particles.mass
    kind = particles.kind
    start = neighbours.start
    index = neighbours.index
    h = support.h
    period = support.period
    inverse_period = support.inverse_period
    shift = fields.shift
    velocity = fields.velocity
    polymer = fields.polymer
    velocity_increment = increments.velocity
    density_increment = increments.density
    polymer_increment = increments.polymer
    dim = position.shape[1]
    three = dim == 3
    modes = polymer.shape[1]
    comps = polymer.shape[2]
    has_polymer = polymer.shape[0] > 0
    w0 = kernel_factor(dim, h)
    f_scale = gradient_scale(w0, h)
    inv_h = 1.0 / h
    for i in nb.prange(neighbours.rows):
        for d in range(dim):
            velocity_increment[i, d] = 0.0
        density_increment[i] = 0.0
        if has_polymer:
            for m in range(modes):
                for c in range(comps):
                    polymer_increment[i, m, c] = 0.0
        if kind[i] != FLUID:
            continue
        sx = shift[i, 0]
        sy = shift[i, 1]
        sz = shift[i, 2] if three else 0.0
        if sx == 0.0 and sy == 0.0 and sz == 0.0:
            continue
        # L_i = -sum_j V_j F_j dx (x) dx, symmetric
        lxx = 0.0
        lxy = 0.0
        lxz = 0.0
        lyy = 0.0
        lyz = 0.0
        lzz = 0.0
        for s in range(start[i], start[i + 1]):
            j = index[s]
            if kind[j] != FLUID:
                continue
            dx, dy, dz, _, _, t = pair_geometry(position, i, j, three, True, period, inverse_period, inv_h)
            f = -gradient_factor_of(t, f_scale) * mass[j] / density[j]
            lxx += f * dx * dx
            lxy += f * dx * dy
            lyy += f * dy * dy
            if three:
                lxz += f * dx * dz
                lyz += f * dy * dz
                lzz += f * dz * dz
        # e = L^-1 shift
        if three:
            c00 = lyy * lzz - lyz * lyz
            c01 = lxz * lyz - lxy * lzz
            c02 = lxy * lyz - lxz * lyy
            det = lxx * c00 + lxy * c01 + lxz * c02
            if det < 0.1:
                continue
            c11 = lxx * lzz - lxz * lxz
            c12 = lxy * lxz - lxx * lyz
            c22 = lxx * lyy - lxy * lxy
            ex = (c00 * sx + c01 * sy + c02 * sz) / det
            ey = (c01 * sx + c11 * sy + c12 * sz) / det
            ez = (c02 * sx + c12 * sy + c22 * sz) / det
        else:
            det = lxx * lyy - lxy * lxy
            if det < 0.1:
                continue
            ex = (lyy * sx - lxy * sy) / det
            ey = (lxx * sy - lxy * sx) / det
            ez = 0.0
        for s in range(start[i], start[i + 1]):
            j = index[s]
            if kind[j] != FLUID:
                continue
            dx, dy, dz, _, _, t = pair_geometry(position, i, j, three, True, period, inverse_period, inv_h)
            # V_j e . grad_i W_ij
            weight = gradient_factor_of(t, f_scale) * mass[j] / density[j] * (ex * dx + ey * dy + ez * dz)
            for d in range(dim):
                velocity_increment[i, d] += weight * (velocity[j, d] - velocity[i, d])
            density_increment[i] += weight * (density[j] - density[i])
            if has_polymer:
                for m in range(modes):
                    for c in range(comps):
                        polymer_increment[i, m, c] += weight * (polymer[j, m, c] - polymer[i, m, c])


@nb.njit(cache=True, parallel=True)
def apply_field_increments(velocity, density, polymer, velocity_increment, density_increment, polymer_increment,
                           n_owned, moduli):
    """Add the increments. `moduli`: each mode's G0 where `polymer` is tau (the direct form), empty where it is
    psi = log(I + tau/G0): a linear extrapolation of tau can leave the positive-definite cone of I + tau/G0
    where it is nearly singular, so there a mode whose shifted conformation would not be positive definite
    keeps its value (psi is any symmetric tensor)."""
    dim = velocity.shape[1]
    has_polymer = polymer.shape[0] > 0
    check = moduli.shape[0] > 0
    for i in nb.prange(n_owned):
        for d in range(dim):
            velocity[i, d] += velocity_increment[i, d]
        density[i] += density_increment[i]
        if has_polymer:
            for m in range(polymer.shape[1]):
                if check and not _conformation_stays_positive(dim, polymer[i, m], polymer_increment[i, m],
                                                              moduli[m]):
                    continue
                for c in range(polymer.shape[2]):
                    polymer[i, m, c] += polymer_increment[i, m, c]


@nb.njit(cache=True)
def _conformation_stays_positive(dim, tau, increment, modulus):
    """Whether I + (tau + increment)/G0 is positive definite (leading minors; tau in symmetric storage xx, yy,
    xy, zz in 2D and xx, yy, zz, xy, xz, yz in 3D)."""
    g = 1.0 / modulus
    if dim == 2:
        a = 1.0 + (tau[0] + increment[0]) * g
        b = 1.0 + (tau[1] + increment[1]) * g
        d = (tau[2] + increment[2]) * g
        c = 1.0 + (tau[3] + increment[3]) * g if tau.shape[0] > 3 else 1.0
        return a > 0.0 and a * b - d * d > 0.0 and c > 0.0
    a = 1.0 + (tau[0] + increment[0]) * g
    b = 1.0 + (tau[1] + increment[1]) * g
    c = 1.0 + (tau[2] + increment[2]) * g
    d = (tau[3] + increment[3]) * g
    e = (tau[4] + increment[4]) * g
    f = (tau[5] + increment[5]) * g
    det = a * (b * c - f * f) - d * (d * c - f * e) + e * (d * f - b * e)
    return a > 0.0 and a * b - d * d > 0.0 and det > 0.0
