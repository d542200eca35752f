"""Polymer-stress passes of the viscoelastic models: point-wise rates, wall values, the total stress.

The stress of each mode lives in `polymer_stress[i, mode, :]` in the storage of
csph.physics.rheology (3D: xx, yy, zz, xy, xz, yz; 2D: xx, yy, xy, zz). Its rate is the model's
point-wise rate from the particle's velocity gradient (paper eq. 18 with the corrected 19).
Wall particles take their polymer stress from their fluid neighbours with the weights of eq. (35)
(csph.sph.wall_values, in the same loop as their pressure).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from csph.physics.log_conformation import log_conformation_rate, stress_from_log
from csph.physics.rheology import P_MODULUS, mode_stress_rate, stress_tensor
from csph.sph.kinds import FLUID, WALL


@nb.njit(cache=True, parallel=True)
def polymer_stress_rates(model, velocity_gradient, polymer_stress, params, kind, n_owned, polymer_stress_rate):
    """d(tau)/dt of every mode of every fluid particle; zero for the rest (an inlet reserve released as fluid
    takes its first half step from the rates of its last evaluation, as a reserve)."""
    dim = int(math.sqrt(velocity_gradient.shape[1]) + 0.5)
    modes = polymer_stress.shape[1]
    for i in nb.prange(n_owned):
        if kind[i] != FLUID:
            polymer_stress_rate[i] = 0.0
            continue
        for m in range(modes):
            mode_stress_rate(model, dim, velocity_gradient[i], polymer_stress[i, m], params[m],
                             polymer_stress_rate[i, m])


@nb.njit(cache=True, parallel=True)
def total_extra_stress(polymer_stress, velocity_gradient, solvent_viscosity, kind, n_owned, extra_stress):
    """extra_stress = sum over modes of the polymer stress (in-plane components), plus the solvent's
    eta_s (L + L^T) when solvent_viscosity > 0 (the paper's eq. 17 form), for fluid and wall particles."""
    modes = polymer_stress.shape[1]
    nsym = extra_stress.shape[1]
    dim = 2 if nsym == 3 else 3
    for i in nb.prange(n_owned):
        for c in range(nsym):
            extra_stress[i, c] = 0.0
        if kind[i] != FLUID and kind[i] != WALL:
            continue
        for m in range(modes):
            for c in range(nsym):  # 2D: (xx, yy, xy) are the first three of (xx, yy, xy, zz)
                extra_stress[i, c] += polymer_stress[i, m, c]
        if solvent_viscosity > 0.0:
            L = velocity_gradient[i]
            if dim == 2:
                extra_stress[i, 0] += 2.0 * solvent_viscosity * L[0]
                extra_stress[i, 1] += 2.0 * solvent_viscosity * L[3]
                extra_stress[i, 2] += solvent_viscosity * (L[1] + L[2])
            else:
                extra_stress[i, 0] += 2.0 * solvent_viscosity * L[0]
                extra_stress[i, 1] += 2.0 * solvent_viscosity * L[4]
                extra_stress[i, 2] += 2.0 * solvent_viscosity * L[8]
                extra_stress[i, 3] += solvent_viscosity * (L[1] + L[3])
                extra_stress[i, 4] += solvent_viscosity * (L[2] + L[6])
                extra_stress[i, 5] += solvent_viscosity * (L[5] + L[7])


@nb.njit(cache=True)
def conformation_check(polymer_stress, params, velocity_gradient, kind, n_owned):
    """First fluid particle whose conformation I + tau/G0 of some mode is not positive definite:
    (particle, mode, local Weissenberg number lambda0b sqrt(2 D:D)), or (-1, -1, 0)."""
    dim = int(math.sqrt(velocity_gradient.shape[1]) + 0.5)
    modes = polymer_stress.shape[1]
    for i in range(n_owned):
        if kind[i] != FLUID:
            continue
        for m in range(modes):
            g = params[m, 0]
            xx, yy, zz, xy, xz, yz = stress_tensor(dim, polymer_stress[i, m])
            a = 1.0 + xx / g
            b = 1.0 + yy / g
            c = 1.0 + zz / g
            d = xy / g
            e = xz / g
            f = yz / g
            minor2 = a * b - d * d
            det = a * (b * c - f * f) - d * (d * c - f * e) + e * (d * f - b * e)
            if not (a > 0.0 and minor2 > 0.0 and det > 0.0):
                L = velocity_gradient[i]
                s2 = 0.0
                for p in range(dim):
                    for q in range(dim):
                        dpq = 0.5 * (L[p * dim + q] + L[q * dim + p])
                        s2 += dpq * dpq
                return i, m, params[m, 1] * math.sqrt(2.0 * s2)
    return -1, -1, 0.0


@nb.njit(cache=True, parallel=True)
def log_conformation_rates(model, velocity_gradient, log_conformation, params, kind, n_owned, rate):
    """d(psi)/dt of every mode of every fluid particle; zero for the rest (as csph.sph.polymer's
    polymer_stress_rates)."""
    dim = int(math.sqrt(velocity_gradient.shape[1]) + 0.5)
    modes = log_conformation.shape[1]
    for i in nb.prange(n_owned):
        if kind[i] != FLUID:
            rate[i] = 0.0
            continue
        for m in range(modes):
            log_conformation_rate(model, dim, velocity_gradient[i], log_conformation[i, m], params[m], rate[i, m])


@nb.njit(cache=True, parallel=True)
def polymer_stress_from_log(log_conformation, params, kind, n_owned, polymer_stress):
    """tau = G0 (exp(psi) - I) of every mode of every fluid particle (walls take theirs by eq. 35)."""
    comps = log_conformation.shape[2]
    dim = 3 if comps == 6 else 2
    modes = log_conformation.shape[1]
    for i in nb.prange(n_owned):
        if kind[i] != FLUID:
            continue
        for m in range(modes):
            stress_from_log(dim, log_conformation[i, m], params[m, P_MODULUS], polymer_stress[i, m])
