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

The loop takes its arrays in named groups: `WallFields` (the particle state it reads), `NeighbourRows`
and `KernelSupport` (csph.sph.groups), `WallParameters` (the rest pressure and the hydrostatic term) and
`WallValues` (what the walls take: read at fluid rows, written at wall and reserve rows).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numba as nb
import numpy as np

from csph.sph.kinds import FLUID, RESERVE, WALL
from csph.sph.loop_options import LoopOptions
from csph.sph.pair_terms import pair_offset


class WallFields(NamedTuple):
    """The particle state the loop reads (rows: owned particles, then halo copies)."""

    position: np.ndarray  # (n, dim)
    velocity: np.ndarray  # (n, dim): a moving wall's own velocity, zero for a wall at rest
    density: np.ndarray
    kind: np.ndarray


class WallParameters(NamedTuple):
    """The pressure of a wall without fluid neighbours and the hydrostatic term of eq. (35)."""

    rest_pressure: float
    gravity: np.ndarray  # (dim,)
    hydrostatic: bool  # add rho_f g.(x_w - x_f) to the fluid's pressure


class WallValues(NamedTuple):
    """What the walls take from the fluid: the fluid rows' values are read, the wall and reserve rows' written."""

    pressure: np.ndarray
    no_slip_velocity: np.ndarray  # (n, dim): walls' ghost velocity, the others' own velocity (written for all)
    polymer_stress: np.ndarray  # (n, modes, components); not read without options.polymer (any 3D float array)


def wall_values_kernel(options: LoopOptions):
    """The loop for the run's dimension, periodicity and polymer stress; called as
    kernel(fields: WallFields, neighbours: NeighbourRows, support: KernelSupport, parameters: WallParameters,
    values: WallValues)."""
    options.check()
    return _wall_values_kernel(options.dim, bool(options.periodic), bool(options.polymer))


@functools.lru_cache(maxsize=None)
def _wall_values_kernel(dim: int, periodic: bool, polymer: bool):
    three = dim == 3
    with_period = periodic
    with_polymer = polymer

    @nb.njit(cache=True, parallel=True)
    def wall_values(fields, neighbours, support, parameters, values):
        position = fields.position
        velocity = fields.velocity
        density = fields.density
        kind = fields.kind
        start = neighbours.start
        index = neighbours.index
        period = support.period
        inverse_period = support.inverse_period
        rest_pressure = parameters.rest_pressure
        gravity = parameters.gravity
        hydrostatic = parameters.hydrostatic
        pressure = values.pressure
        no_slip_velocity = values.no_slip_velocity
        polymer_stress = values.polymer_stress
        radius = 2.0 * support.h
        modes = polymer_stress.shape[1]
        comps = polymer_stress.shape[2]
        for i in nb.prange(neighbours.rows):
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
                if r >= radius:
                    continue
                w = radius - r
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
