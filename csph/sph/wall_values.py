"""What the wall particles take from the fluid (paper eq. 35), compiled per option set.

For each wall particle, over its fluid neighbours f with the weights w = 2h - r of eq. (35):
- pressure p_w = sum_f p_f w / sum_f w; with `hydrostatic`, rho_f g.(x_w - x_f) is added to p_f
  (Adami et al. 2012);
- the ghost velocity 2 u_wall - sum_f u_f w / sum_f w (Adami et al. 2012; u_wall is zero unless the
  wall moves), which enters only the viscous terms and the velocity gradient, so the wall holds no slip;
- with polymer stress, each mode's stress sum_f tau_f w / sum_f w.
A wall particle without fluid neighbours keeps the rest pressure, its own velocity as ghost velocity
and no polymer stress. Fluid rows of `no_slip_velocity` are the particle's own velocity.

Inlet-reserve particles take their pressure the same way (the fluid just past the exit sets it);
their `no_slip_velocity` is their own (the inlet velocity) and their polymer stress is zero (fresh
melt). One loop does all three,
so a viscoelastic run pays one pass over the wall particles' neighbours, not two.
"""

from __future__ import annotations

import functools

import numba as nb
import numpy as np

from csph.sph.kinds import FLUID, RESERVE, WALL
from csph.sph.loop_options import LoopOptions
from csph.sph.pair_terms import pair_offset


def wall_values_kernel(options: LoopOptions):
    """Signature: (position, velocity, pressure, density, polymer_stress, kind, start, index, n_owned, h,
    period, inverse_period, rest_pressure, gravity, hydrostatic, no_slip_velocity). Without polymer stress
    (options.polymer) the polymer_stress argument is not read (any 3D float array)."""
    options.check()
    return _wall_values_kernel(options.dim, bool(options.periodic), bool(options.polymer))


@functools.lru_cache(maxsize=None)
def _wall_values_kernel(dim: int, periodic: bool, polymer: bool):
    three = dim == 3
    with_period = periodic
    with_polymer = polymer

    @nb.njit(cache=True, parallel=True)
    def wall_values(position, velocity, pressure, density, polymer_stress, kind, start, index, n_owned, h, period,
                    inverse_period, rest_pressure, gravity, hydrostatic, no_slip_velocity):
        support = 2.0 * h
        modes = polymer_stress.shape[1]
        comps = polymer_stress.shape[2]
        for i in nb.prange(n_owned):
            reserve = kind[i] == RESERVE
            if kind[i] != WALL and not reserve:
                for d in range(dim):
                    no_slip_velocity[i, d] = velocity[i, d] if kind[i] == FLUID else 0.0
                continue
            if with_polymer:
                for m in range(modes):
                    for c in range(comps):
                        polymer_stress[i, m, c] = 0.0
            weight_sum = 0.0
            p_sum = 0.0
            ux = 0.0
            uy = 0.0
            uz = 0.0
            for s in range(start[i], start[i + 1]):
                j = index[s]
                if kind[j] != FLUID:
                    continue
                dx, dy, dz = pair_offset(position, i, j, three, with_period, period, inverse_period)
                r = np.sqrt(dx * dx + dy * dy + dz * dz)
                if r >= support:
                    continue
                w = support - r
                weight_sum += w
                pj = pressure[j]
                if hydrostatic:
                    gdotx = gravity[0] * dx + gravity[1] * dy
                    if three:
                        gdotx += gravity[2] * dz
                    pj += density[j] * gdotx
                p_sum += pj * w
                ux += velocity[j, 0] * w
                uy += velocity[j, 1] * w
                if three:
                    uz += velocity[j, 2] * w
                if with_polymer and not reserve:
                    for m in range(modes):
                        for c in range(comps):
                            polymer_stress[i, m, c] += w * polymer_stress[j, m, c]
            if weight_sum > 0.0:
                inv = 1.0 / weight_sum
                pressure[i] = p_sum * inv
                # 2 u_wall - u_fluid: the wall's own velocity is zero unless it moves (wall motion)
                no_slip_velocity[i, 0] = 2.0 * velocity[i, 0] - ux * inv
                no_slip_velocity[i, 1] = 2.0 * velocity[i, 1] - uy * inv
                if three:
                    no_slip_velocity[i, 2] = 2.0 * velocity[i, 2] - uz * inv
                if with_polymer:
                    for m in range(modes):
                        for c in range(comps):
                            polymer_stress[i, m, c] *= inv
            else:
                pressure[i] = rest_pressure
                for d in range(dim):
                    no_slip_velocity[i, d] = velocity[i, d]
            if reserve:
                for d in range(dim):
                    no_slip_velocity[i, d] = velocity[i, d]

    return wall_values
