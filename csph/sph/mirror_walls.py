"""Mirror walls (wall_particles.treatment: mirror): each wall particle takes the fluid's values at its mirror
point across the wall surface, interpolated with quadratic consistency.

A wall particle at x_w, a depth d behind the surface, has its mirror point x_m = x_w + 2 d n in the fluid (n the
surface's normal into the fluid; at an edge or a corner the reflection through every wall whose solid side
holds the point, so through the corner point: csph.scene.mirror). Over the fluid particles j within the
kernel's support of x_m, with r_j = (x_j - x_m) / h, w_j = V_j W(|x_j - x_m|, h) and the polynomial basis
P(r) = [1, r, r r] (6 terms in 2D, 10 in 3D), the moving-least-squares weights

    psi_j = w_j (M^-1 P(r_j))_0,   M = sum_j w_j P(r_j) P(r_j)^T,

reproduce polynomials up to the second degree exactly (Liu & Liu 2006; the fixed ghost particles of Marrone
et al. 2011 use the linear basis), where the Shepard weights w_j / sum w_j of eq. (35) reproduce only
constants; rows 1 to dim of M^-1 give the gradient at x_m the same way. The wall particle takes

- with Morris's and the split viscous form, the ghost velocity 4 u_wall - 3 u(x_m) + (x_m - x_w) . grad u(x_m)
  tangentially (the odd mirror 2 u_wall - u(x_m) normally): the value at the wall particle of the
  quadratic along the normal that has the wall's velocity on the surface and the fluid's value and normal
  derivative at the mirror point. A parabolic profile is continued exactly, so the viscous term of the fluid
  next to the wall sees a continuous second derivative; the odd mirror 2 u_wall - u(x_m) flips its sign there,
  which leaves an error of order one in the first fluid row's viscous force (measured: 0.35 F on plane
  Poiseuille at any resolution, against 0.81 F at 20 across and 2.1 F at 40 with eq. (35));
- with the stress form, whose wall rows take a velocity gradient of their own from the ghost velocities of
  their neighbours, the odd mirror 2 u_wall - u(x_m) in every component: the continued profile's deeper
  layers (up to three times the fluid's velocity) made the stress form unstable (measured: start-up
  Poiseuille at 20 across stopped at t = 0.34 s, the D / 4 round jet at its coiling);
- the pressure p(x_m) + (x_w - x_m) . grad p(x_m), within the fluid's pressures around x_m widened by rho0 |g|
  |x_m - x_w|: the fluid's pressure continued linearly into the wall (as
  the modified dynamic boundary condition of English et al. 2022 continues the density): at rest that is the
  hydrostatic pressure of Adami et al. 2012, with the body force inside the gradient, and where the fluid
  decelerates against the wall (a jet's impact) its pressure rising towards the wall rises on into it, so the
  wall pushes back; the mirror point's own pressure would leave the wall below the fluid next to it there
  (measured: the D / 4 round jet went through the floor at its landing);
- each polymer mode's stress tau(x_m): zero normal gradient across the wall.

Where the mirror point's support is too thin for the quadratic fit (a corner of three walls, a film: see
QUADRATIC_CONDITIONING) the fit is linear, and where it is too thin for that (a film one particle thick, a jet's
first contact) the wall particle keeps the values of eq. (35) that csph.sph.wall_values gave it; `fell_back`
records which (0, 1, 2; 3 for a row that is no wall, or a wall row with no fluid near, which no fluid reads).
Fluid moving onto the wall (APPROACH) keeps eq. (35)'s ghost velocity and polymer stress too (fell_back 2), and
its pressure passes from the fit's to eq. (35)'s over PRESSURE_BLEND_START to PRESSURE_BLEND_END.

The fluid is binned once per call into cells at least h wide (MirrorGrid: the 5^dim cells around the mirror
point's hold its support, about half the candidates of the neighbour grid's 3^dim), halo rows included: under
MPI the halo reaches twice the walls' depth further than the neighbour list's radius (csph.engine.system).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numba as nb
import numpy as np

from csph.physics.kernels import kernel_factor, kernel_value_of, support_gap
from csph.sph.kinds import FLUID, WALL
from csph.sph.loop_options import LoopOptions


class MirrorFields(NamedTuple):
    """The particle state the loop reads (rows: owned, then halo copies)."""

    position: np.ndarray  # (n, dim)
    velocity: np.ndarray  # (n, dim): the fluid's velocity, a wall's own (zero at rest)
    density: np.ndarray
    mass: np.ndarray
    pressure: np.ndarray  # read at fluid rows, written at wall rows
    kind: np.ndarray
    mirror_offset: np.ndarray  # (n, dim): x_m - x_w of a wall row (it moves with a moving wall); not read at others
    free_slip: np.ndarray  # (n,) int8: 1 at a free-slip wall's rows
    # the neighbour list's row starts: a wall row with an empty row has no fluid within the search radius, no
    # fluid reads it before the next build, and it is skipped (fell_back 3)
    listed: np.ndarray
    hydrostatic_gradient: float  # rho0 |g| [Pa/m]: how much the wall's pressure may exceed the fluid's per metre


class FluidCells(NamedTuple):
    """The fluid rows binned into the window of a grid's cells (at least h wide) that holds them (bin_fluid,
    fluid_window, MirrorGrid)."""

    lower: np.ndarray  # (dim,) the grid's lower corner
    cell_size: np.ndarray  # (dim,) at least h
    grid_cells: np.ndarray  # (dim,) int64, the grid's cells
    first: np.ndarray  # (dim,) int64, the window's first cell in the grid
    n_cells: np.ndarray  # (dim,) int64, the window's cells
    periodic: np.ndarray  # (dim,) bool
    cell_start: np.ndarray  # (total cells + 1,)
    order: np.ndarray  # fluid rows by cell
    max_candidates: int  # 5^dim times the most fluid rows in one cell: the most a mirror point's stencil holds
    chunks: int  # the wall rows are fitted in this many chunks (16 per thread), each with its work buffers


class MirrorValues(NamedTuple):
    """What the walls take: written at the wall rows whose mirror point is well supported."""

    pressure: np.ndarray
    no_slip_velocity: np.ndarray  # (n, dim)
    polymer_stress: np.ndarray  # (n, modes, components); not read without polymer stress
    fell_back: np.ndarray  # (n,) int8: 0 quadratic fit, 1 linear, 2 none (eq. (35)'s values kept), 3 no wall or not read


# the least det(M) / prod(diag M) (1 for an orthogonal basis, 0 for a singular one) a fit is taken at. On the
# d0 lattice at h = 1.3 d0 the quadratic fit has 0.40 (2D) and 0.25 (3D) in a full support, 0.021 and 0.008 next
# to a plane wall, 1.3e-3 and 3.1e-4 in a corner of two walls, 1.3e-5 in a corner of three (3D, taken linear),
# and 1e-16 over a film two particles thick; the linear fit 0.54 to 1 wherever the support holds two layers
QUADRATIC_CONDITIONING = 1e-4
LINEAR_CONDITIONING = 0.05
# and the least sum_j V_j W_j (the kernel's fill at the mirror point: 1 in the fluid's bulk, about 0.5 on a flat
# free surface, 0.8 to 1 at the mirror points of a plane wall's layers): a few particles in a well shaped cluster
# (a jet's first contact with the floor) pass the conditioning, but their fit extrapolates wildly (measured: the
# D / 4 round jet stopped at its landing); they keep eq. (35)'s values
QUADRATIC_FILL = 0.6
LINEAR_FILL = 0.4
# fluid at the mirror point moving onto the wall faster than this fraction of its speed relative to the wall
# keeps eq. (35)'s ghost velocity and polymer stress (a wall-bounded flow's normal velocity is a small fraction:
# spin-down's 0.3 %)
APPROACH = 0.2
# and its pressure passes from the fit's to eq. (35)'s linearly between these fractions, so that a wall row whose
# fluid turns onto it (a splash running up a wall) does not jump between the two from one step to the next
PRESSURE_BLEND_START = 0.1
PRESSURE_BLEND_END = 0.3


class MirrorGrid:
    """The cells the fluid is binned into for the mirror points: the search region cut into cells at least h wide
    (a whole number of them along periodic axes, at least five)."""

    def __init__(self, lower, upper, h, periodic):
        self.lower = np.asarray(lower, dtype=np.float64)
        extent = np.asarray(upper, dtype=np.float64) - self.lower
        self.n_cells = np.maximum(np.floor(extent / h).astype(np.int64), 5)
        self.cell_size = extent / self.n_cells
        self.periodic = np.asarray(periodic, dtype=np.bool_)


@nb.njit(cache=True)
def _grid_cell(x, lower, cell_size, grid_cells, periodic, d):
    """The grid's cell of x along axis d, clamped into the grid (wrapped on a periodic axis)."""
    c = int(np.floor((x[d] - lower[d]) / cell_size[d]))
    if periodic[d]:
        c %= grid_cells[d]
    elif c < 0:
        c = 0
    elif c >= grid_cells[d]:
        c = grid_cells[d] - 1
    return c


@nb.njit(cache=True)
def _cell_of(x, lower, cell_size, grid_cells, first, n_cells, periodic, dim):
    """Per-axis cell of point x in the window of n_cells cells from the grid's cell `first`, clamped into the
    window (wrapped on periodic axes, whose window is the whole grid)."""
    cell = np.empty(dim, dtype=np.int64)
    for d in range(dim):
        c = _grid_cell(x, lower, cell_size, grid_cells, periodic, d) - first[d]
        cell[d] = min(max(c, 0), n_cells[d] - 1)
    return cell


@nb.njit(cache=True)
def fluid_window(position, kind, rows, lower, cell_size, grid_cells, periodic):
    """(first, n_cells): the window of the grid's cells that holds the fluid among the first `rows` rows, widened
    by three cells on each side (the whole grid along periodic axes). A mirror point outside it has no fluid
    within two cells, where its support lies, and its stencil around the window's edge cell finds none either;
    binning the window instead of the whole grid makes a pass cost nothing where the fluid fills a small part
    of the region (a jet entering a mould)."""
    dim = position.shape[1]
    low = np.full(dim, np.iinfo(np.int64).max, dtype=np.int64)
    high = np.full(dim, -1, dtype=np.int64)
    for i in range(rows):
        if kind[i] != FLUID:
            continue
        for d in range(dim):
            c = _grid_cell(position[i], lower, cell_size, grid_cells, periodic, d)
            low[d] = min(low[d], c)
            high[d] = max(high[d], c)
    first = np.zeros(dim, dtype=np.int64)
    n_cells = np.ones(dim, dtype=np.int64)
    if high[0] < 0:
        return first, n_cells  # no fluid: one empty cell
    for d in range(dim):
        if periodic[d]:
            n_cells[d] = grid_cells[d]
        else:
            first[d] = max(low[d] - 3, 0)
            n_cells[d] = min(high[d] + 3, grid_cells[d] - 1) - first[d] + 1
    return first, n_cells


@nb.njit(cache=True)
def bin_fluid(position, kind, rows, lower, cell_size, grid_cells, first, n_cells, periodic):
    """(cell_start, order, most rows in one cell) of the fluid among the first `rows` rows (owned and halo), by
    linear cell of the window (x fastest)."""
    dim = position.shape[1]
    total = 1
    for d in range(dim):
        total *= n_cells[d]
    linear = np.full(rows, -1, dtype=np.int64)
    counts = np.zeros(total + 1, dtype=np.int64)
    for i in range(rows):
        if kind[i] != FLUID:
            continue
        cell = _cell_of(position[i], lower, cell_size, grid_cells, first, n_cells, periodic, dim)
        c = 0
        stride = 1
        for d in range(dim):
            c += cell[d] * stride
            stride *= n_cells[d]
        linear[i] = c
        counts[c + 1] += 1
    most = 0
    for c in range(total):
        most = max(most, counts[c + 1])
        counts[c + 1] += counts[c]
    cell_start = counts.copy()
    order = np.empty(cell_start[total], dtype=np.int64)
    fill = counts[:total].copy()
    for i in range(rows):
        c = linear[i]
        if c >= 0:
            order[fill[c]] = i
            fill[c] += 1
    return cell_start, order, most


def mirror_values_kernel(options: LoopOptions, stress_form: bool, frozen: bool = False):
    """The loop for the run's dimension, periodicity, polymer stress and whether the solvent's viscous form is the
    stress form (scheme.viscous_form, which the implicit solve removes from the rates loop's options); called as
    kernel(fields: MirrorFields, cells: FluidCells, rows: int, support: KernelSupport, values: MirrorValues).

    frozen: the implicit solve's variant, linear in the velocity. It reads each row's fit (values.fell_back, as
    the last pass that was not frozen chose it) instead of choosing, and neither keeps eq. (35)'s values for fluid
    that approaches the wall nor limits the ghost velocity: both depend on the velocity, and a Krylov solver
    needs an operator that is linear in its vector (the solve adds the limits' effect at the step's state as a
    constant, csph.engine.viscous_solve)."""
    options.check()
    return _mirror_values_kernel(options.dim, bool(options.periodic), bool(options.polymer), not stress_form,
                                 bool(frozen))


@functools.lru_cache(maxsize=None)
def _mirror_values_kernel(dim: int, periodic: bool, polymer: bool, quadratic_ghost: bool, frozen: bool):
    three = dim == 3
    with_period = periodic
    with_polymer = polymer
    continued = quadratic_ghost
    chosen = frozen
    linear_size = dim + 1
    quadratic_size = (dim + 1) * (dim + 2) // 2

    @nb.njit(cache=True, parallel=True)
    def mirror_values(fields, cells, rows, support, values):
        position = fields.position
        velocity = fields.velocity
        density = fields.density
        mass = fields.mass
        kind = fields.kind
        offset_of = fields.mirror_offset
        h = support.h
        inv_h = 1.0 / h
        period = support.period
        inverse_period = support.inverse_period
        w0 = kernel_factor(dim, h)
        cell_start = cells.cell_start
        order = cells.order
        n_cells = cells.n_cells
        grid_periodic = cells.periodic
        pressure_in = fields.pressure
        pressure = values.pressure
        no_slip_velocity = values.no_slip_velocity
        polymer_stress = values.polymer_stress
        fell_back = values.fell_back
        modes = polymer_stress.shape[1]
        comps = polymer_stress.shape[2]
        # the cells are at least h wide: the support of the mirror point lies in the 5^dim cells around its own
        span = 5 if three else 1  # cells along z around the mirror point's
        # rows in chunks, each with its own work buffers (an allocation per row would cost more than its fit)
        n_chunks = min(rows, cells.chunks)
        per_chunk = (rows + n_chunks - 1) // n_chunks if n_chunks > 0 else 0
        for chunk in nb.prange(n_chunks):
            near = np.empty(cells.max_candidates, dtype=np.int64)
            weight = np.empty(cells.max_candidates)
            offset = np.empty((cells.max_candidates, 3))
            bases = np.empty((cells.max_candidates, quadratic_size))  # the basis at each candidate
            inverse = np.zeros((quadratic_size, quadratic_size))
            moments = np.zeros((quadratic_size, quadratic_size))
            saved = np.zeros((quadratic_size, quadratic_size))
            slope_row = np.zeros(quadratic_size)
            u_m = np.zeros(3)
            slope_m = np.zeros(3)
            xm = np.zeros(3)
            u_low = np.zeros(3)
            u_high = np.zeros(3)
            polymer_m = np.zeros((modes, comps))
            for i in range(chunk * per_chunk, min(rows, (chunk + 1) * per_chunk)):
                decided = 0
                if chosen:
                    decided = fell_back[i]
                    if decided >= 2:  # eq. (35)'s values, or no wall
                        continue
                else:
                    fell_back[i] = 0
                    if kind[i] != WALL:
                        fell_back[i] = 3  # not a wall: nothing to fit, not counted
                        continue
                    if fields.listed[i + 1] == fields.listed[i]:
                        fell_back[i] = 3
                        continue
                for d in range(dim):
                    xm[d] = position[i, d] + offset_of[i, d]
                home = _cell_of(xm, cells.lower, cells.cell_size, cells.grid_cells, cells.first, n_cells,
                                grid_periodic, dim)
                # the fluid within the support of the mirror point: row, weight V_j W and (x_j - x_m) / h
                count = 0
                for oz in range(span):
                    for oy in range(5):
                        for ox in range(5):
                            c, ok = _stencil_cell(home, ox, oy, oz, n_cells, grid_periodic, three)
                            if not ok:
                                continue
                            for s in range(cell_start[c], cell_start[c + 1]):
                                j = order[s]
                                w, rx, ry, rz = _mirror_weight(position, density, mass, xm, j, three, with_period,
                                                               period, inverse_period, inv_h, w0)
                                if w == 0.0:
                                    continue
                                near[count] = j
                                weight[count] = w
                                offset[count, 0] = rx
                                offset[count, 1] = ry
                                offset[count, 2] = rz
                                count += 1
                # the moments' lower triangle, once: the linear basis is the quadratic one's leading part, so its
                # moments are the leading block
                saved[:, :] = 0.0
                for k in range(count):
                    _basis(offset[k, 0], offset[k, 1], offset[k, 2], three, True, bases[k])
                    for a in range(quadratic_size):
                        wa = weight[k] * bases[k, a]
                        for b in range(a + 1):
                            saved[a, b] += wa * bases[k, b]
                # quadratic consistency where the support allows it, else linear, else eq. (35)'s values stay
                size = 0
                for attempt in range(2):
                    if chosen and attempt != decided:
                        continue
                    trial = quadratic_size if attempt == 0 else linear_size
                    moments[:trial, :trial] = saved[:trial, :trial]
                    quadratic = trial > linear_size
                    limit = QUADRATIC_CONDITIONING if quadratic else LINEAR_CONDITIONING
                    fill = QUADRATIC_FILL if quadratic else LINEAR_FILL
                    if count >= trial and saved[0, 0] >= fill and _inverse(moments, trial, limit, inverse):
                        size = trial
                        break
                    if not chosen:
                        fell_back[i] += 1
                if size == 0:
                    continue
                # (x_m - x_w) . grad as weights on the basis: rows 1 to dim of the inverse along x_m - x_w
                for b in range(size):
                    along = 0.0
                    for a in range(dim):
                        along += offset_of[i, a] * inverse[a + 1, b]
                    slope_row[b] = along * inv_h
                # the weights of the value (row 0 of the inverse) and of (x_m - x_w) . grad (rows 1 to dim)
                p_m = 0.0
                p_slope = 0.0
                u_m[:] = 0.0
                slope_m[:] = 0.0
                if with_polymer:
                    polymer_m[:, :] = 0.0
                p_low = np.inf
                p_high = -np.inf
                for d in range(dim):
                    u_low[d] = np.inf
                    u_high[d] = -np.inf
                for k in range(count):
                    j = near[k]
                    p_low = min(p_low, pressure_in[j])
                    p_high = max(p_high, pressure_in[j])
                    for d in range(dim):
                        u_low[d] = min(u_low[d], velocity[j, d])
                        u_high[d] = max(u_high[d], velocity[j, d])
                    psi = 0.0
                    slope = 0.0
                    for b in range(size):
                        psi += inverse[0, b] * bases[k, b]
                        slope += slope_row[b] * bases[k, b]
                    psi *= weight[k]
                    slope *= weight[k]
                    p_m += psi * pressure_in[j]
                    p_slope += slope * pressure_in[j]
                    for d in range(dim):
                        u_m[d] += psi * velocity[j, d]
                        slope_m[d] += slope * velocity[j, d]
                    if with_polymer:
                        for m in range(modes):
                            for c in range(comps):
                                polymer_m[m, c] += psi * polymer_stress[j, m, c]
                distance = 0.0
                for d in range(dim):
                    distance += offset_of[i, d] ** 2
                distance = np.sqrt(distance)
                # fluid that moves onto the wall (a jet's landing, a front hitting a wall) keeps eq. (35)'s ghost
                # velocity and polymer stress and, blended in, its pressure: the fits extrapolate across the steep
                # gradients there, and even limited they let it through the wall (measured: the D / 4 round jet
                # stopped at its landing)
                approach = 0.0
                relative = 0.0
                for d in range(dim):
                    approach += (u_m[d] - velocity[i, d]) * offset_of[i, d] / distance
                    relative += (u_m[d] - velocity[i, d]) ** 2
                # the fluid's pressure continued linearly to the wall particle: hydrostatic at rest (the body force
                # is in the gradient), and higher in the wall where fluid decelerates against it (an impact);
                # limited to the fluid's pressures around the mirror point widened by the hydrostatic pressure
                # over x_m - x_w, so that a fit across a sharp front (an impact) neither pulls the wall below the
                # fluid's pressures nor pushes it far above them (measured: a margin of the pressures' spread let
                # the dam break's run-up compress a particle past the guard)
                margin = fields.hydrostatic_gradient * distance
                wall_pressure = min(max(p_m - p_slope, p_low - margin), p_high + margin)
                # the share of the fluid's speed relative to the wall that moves onto it
                onto = -approach / np.sqrt(relative) if relative > 0.0 else 0.0
                if not chosen:
                    share = min(max((onto - PRESSURE_BLEND_START) / (PRESSURE_BLEND_END - PRESSURE_BLEND_START),
                                    0.0), 1.0)
                    # pressure[i] holds eq. (35)'s value (csph.sph.wall_values wrote it; the implicit solve's choice
                    # pass writes into a scratch array it does not read)
                    wall_pressure = share * pressure[i] + (1.0 - share) * wall_pressure
                pressure[i] = wall_pressure
                if not chosen and onto > APPROACH:
                    fell_back[i] = 2
                    continue
                if with_polymer:
                    for m in range(modes):
                        for c in range(comps):
                            polymer_stress[i, m, c] = polymer_m[m, c]
                # the quadratic along the normal through the wall's velocity at the surface and the fluid's value
                # and normal derivative at the mirror point, taken at the wall particle: 4 u_wall - 3 u_m +
                # (x_m - x_w) . grad u_m, exact for a quadratic profile, so that the viscous term of the fluid next
                # to the wall sees a continuous second derivative (the odd mirror 2 u_wall - u_m flips its sign)
                if fields.free_slip[i]:
                    # no shear: the fluid's tangential velocity at the mirror point, its normal one mirrored about
                    # the wall's, u_m + 2 ((u_wall - u_m) . n) n
                    normal_gap = 0.0
                    for d in range(dim):
                        normal_gap += (velocity[i, d] - u_m[d]) * offset_of[i, d] / distance
                    for d in range(dim):
                        no_slip_velocity[i, d] = u_m[d] + 2.0 * normal_gap * offset_of[i, d] / distance
                    continue
                # the normal component: the odd mirror 2 u_wall - u_m (no penetration, as the fluid meets the wall)
                excess = 0.0  # (quadratic - odd) . n
                for d in range(dim):
                    normal = offset_of[i, d] / distance
                    excess += (2.0 * velocity[i, d] - 2.0 * u_m[d] + slope_m[d]) * normal
                for d in range(dim):
                    normal = offset_of[i, d] / distance
                    if continued:
                        ghost = 4.0 * velocity[i, d] - 3.0 * u_m[d] + slope_m[d] - excess * normal
                    else:
                        ghost = 2.0 * velocity[i, d] - u_m[d]
                    # within the range of the fluid's velocities mirrored, 2 u_wall - u_j, widened by half its spread
                    # (a smooth profile's continuation is; a fit across an impact's spreading front need not be)
                    if not chosen:
                        margin = 0.5 * (u_high[d] - u_low[d])
                        ghost = min(max(ghost, 2.0 * velocity[i, d] - u_high[d] - margin),
                                    2.0 * velocity[i, d] - u_low[d] + margin)
                    no_slip_velocity[i, d] = ghost

    return mirror_values


@nb.njit(cache=True, inline="always")
def _basis(rx, ry, rz, three, quadratic, out):
    """The polynomial basis [1, r, (r r)] at the offset r = (x_j - x_m) / h, into out."""
    out[0] = 1.0
    out[1] = rx
    out[2] = ry
    k = 3
    if three:
        out[3] = rz
        k = 4
    if quadratic:
        out[k] = rx * rx
        out[k + 1] = rx * ry
        out[k + 2] = ry * ry
        if three:
            out[k + 3] = rz * rz
            out[k + 4] = rx * rz
            out[k + 5] = ry * rz


@nb.njit(cache=True)
def _inverse(moments, size, conditioning, inverse):
    """inverse[:size, :size] = M^-1 by the Cholesky factors of the symmetric M (overwritten by them); False
    where M is not positive definite or det(M) / prod(diag M) (det = prod(L_kk^2)) <= conditioning."""
    det = 1.0
    for k in range(size):
        det /= moments[k, k] if moments[k, k] > 0.0 else 1.0
    for k in range(size):
        pivot = moments[k, k]
        for m in range(k):
            pivot -= moments[k, m] * moments[k, m]
        if not pivot > 0.0:
            return False
        det *= pivot
        root = np.sqrt(pivot)
        moments[k, k] = root
        for row in range(k + 1, size):
            value = moments[row, k]
            for m in range(k):
                value -= moments[row, m] * moments[k, m]
            moments[row, k] = value / root
    if not det > conditioning:
        return False
    # column c of the inverse: L y = e_c, then L^T x = y
    for c in range(size):
        for k in range(size):
            value = 1.0 if k == c else 0.0
            for m in range(k):
                value -= moments[k, m] * inverse[m, c]
            inverse[k, c] = value / moments[k, k]
        for k in range(size - 1, -1, -1):
            value = inverse[k, c]
            for m in range(k + 1, size):
                value -= moments[m, k] * inverse[m, c]
            inverse[k, c] = value / moments[k, k]
    return True


@nb.njit(cache=True, inline="always")
def _stencil_cell(home, ox, oy, oz, n_cells, periodic, three):
    """(linear cell, whether it exists) of the cell at offset (ox - 2, oy - 2, oz - 2) from `home` (oz unused in
    2D)."""
    offsets = (ox - 2, oy - 2, oz - 2)
    dims = 3 if three else 2
    c = 0
    stride = 1
    for d in range(dims):
        cd = home[d] + offsets[d]
        if periodic[d]:
            cd %= n_cells[d]
        elif cd < 0 or cd >= n_cells[d]:
            return 0, False
        c += cd * stride
        stride *= n_cells[d]
    return c, True


@nb.njit(cache=True, inline="always")
def _mirror_weight(position, density, mass, xm, j, three, with_period, period, inverse_period, inv_h, w0):
    """(V_j W(|x_j - x_m|), (x_j - x_m) / h) for fluid row j; weight 0 outside the support."""
    dx = position[j, 0] - xm[0]
    dy = position[j, 1] - xm[1]
    dz = position[j, 2] - xm[2] if three else 0.0
    if with_period:
        dx -= period[0] * np.rint(dx * inverse_period[0])
        dy -= period[1] * np.rint(dy * inverse_period[1])
        if three:
            dz -= period[2] * np.rint(dz * inverse_period[2])
    q = np.sqrt(dx * dx + dy * dy + dz * dz) * inv_h
    if q >= 2.0:
        return 0.0, 0.0, 0.0, 0.0
    w = mass[j] / density[j] * kernel_value_of(support_gap(q), q, w0)
    return w, dx * inv_h, dy * inv_h, dz * inv_h
