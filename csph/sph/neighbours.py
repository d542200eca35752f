"""Cell-linked-list neighbour search with optional periodic axes.

Particles are binned into cells at least as wide as the search radius and
counting-sorted by cell (x fastest). The neighbours of each particle are
gathered into a compressed list (`start`, `index`): the neighbours of i are
index[start[i]:start[i+1]], i itself excluded. The search runs cell by cell:
the particles of the 3^dim cells around a cell are copied once into contiguous
buffers, shifted onto the nearest periodic image, and every particle of the
cell is tested against them in a loop with no indirection and no minimum image,
which the compiler vectorises (a count pass sizes the list, a fill pass writes it).
The list is built for the first `n_owned` particles and may point at any
particle, halo copies included, so pair loops read halos but write only owned
particles. With `boundary_fluid_only` (every case whose passes read no wall-wall
pair: all but the stress form of the solvent, whose wall rows take a velocity
gradient) the rows of wall and reserve particles hold only their fluid neighbours,
so walls far from the fluid cost neither search nor pair-loop time. Without it,
reserve rows still hold only their fluid neighbours, and a wall row holds all its
neighbours where some fluid lies within the search radius and none elsewhere: the
fluid reads a wall's gradient, and no fluid can come within the support of a wall
it was a radius away from before the list is rebuilt, so a mould's walls far from
the melt cost nothing with the stress form either.

Inlet-reserve particles (kind 2) are binned like the rest: the reservoir behind an
inlet's exit is the upstream support of the fluid that has just entered (they move at
the inlet velocity and take their pressure from the fluid, csph.sph.wall_values).

`spatial_order` gives the permutation that sorts the owned particles by cell;
the engine applies it to the particle state before each rebuild so that
neighbours are close in memory (as DualSPHysics and PySPH do).

The search radius is the kernel support plus a skin, and the pair loops test
r < 2h themselves. The list stays valid while no pair that it leaves out can have
come within the support. Two tests show that, either one sufficing:
- no particle has moved more than half the skin since the build (the Verlet
  test, which every rank of an MPI run can apply to its own rows);
- (one process) the relative motion test of `relative_motion_within`: particles
  whose build cells are near one another have moved by nearly the same amount,
  however far that is. A jet falling at speed or a drop stretched at 100 m/s
  moves much further than half the skin between rebuilds while its neighbours
  move with it, so the list lasts many steps instead of one or two.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from csph.sph.kinds import FLUID, RESERVE, WALL
from csph.sph.search import SKIN_FRACTION, search_radius  # noqa: F401  (re-exported)


@nb.njit(cache=True, inline="always")
def minimum_image(dx: float, length: float, periodic: bool) -> float:
    if periodic:
        if dx > 0.5 * length:
            return dx - length
        if dx < -0.5 * length:
            return dx + length
    return dx


@nb.njit(cache=True, parallel=True)
def _bin_particles(position, kind, n, lower, cell_size, n_cells, periodic, cell):
    """Linear cell index (x fastest) of the first n particles, clamped into the grid. Returns how many
    particles lay outside the grid (inlet reserves, which may sit upstream of it, are not counted)."""
    dim = position.shape[1]
    outside = 0
    for i in nb.prange(n):
        out = 0
        c = 0
        stride = 1
        for d in range(dim):
            cd = int(np.floor((position[i, d] - lower[d]) / cell_size[d]))
            if periodic[d]:
                cd = cd % n_cells[d]
            elif cd < 0:
                cd = 0
                out = 1
            elif cd >= n_cells[d]:
                cd = n_cells[d] - 1
                out = 1
            c += cd * stride
            stride *= n_cells[d]
        cell[i] = c
        if kind[i] != RESERVE:
            outside += out
    return outside


@nb.njit(cache=True)
def _counting_sort(cell, n, total_cells):
    """Stable order of the first n particles by cell (reserves, cell -1, last) and the start of each cell."""
    cell_start = np.zeros(total_cells + 1, dtype=np.int64)
    reserves = 0
    for i in range(n):
        if cell[i] < 0:
            reserves += 1
        else:
            cell_start[cell[i] + 1] += 1
    for c in range(total_cells):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    tail = n - reserves
    for i in range(n):
        c = cell[i]
        if c < 0:
            order[tail] = i
            tail += 1
        else:
            order[fill[c]] = i
            fill[c] += 1
    return cell_start, order


@nb.njit(cache=True, inline="always")
def _collect_candidates(position, c, dim, n_cells, cell_start, order, periodic, period, cx_buf, cy_buf, cz_buf,
                        j_buf):
    """Copy the particles of the 3^dim cells around cell c into contiguous buffers, each shifted by
    the period it needs to be the nearest image of a particle in c. Returns their number.

    Each x-row of three cells is one contiguous range of the sorted order unless it wraps round a
    periodic x axis; the buffers make the distance loops contiguous (and so vectorisable) and
    remove the minimum image from them.
    """
    nx = n_cells[0]
    ny = n_cells[1]
    nz = n_cells[2] if dim == 3 else 1
    ix = c % nx
    iy = (c // nx) % ny
    iz = c // (nx * ny) if dim == 3 else 0
    m = 0
    for oz in range(3 if dim == 3 else 1):
        cz = iz + oz - 1 if dim == 3 else 0
        shift_z = 0.0
        if dim == 3:
            if cz < 0 or cz >= nz:
                if not periodic[2]:
                    continue
                shift_z = period[2] if cz >= nz else -period[2]
                cz = cz % nz
        for oy in range(3):
            cy = iy + oy - 1
            shift_y = 0.0
            if cy < 0 or cy >= ny:
                if not periodic[1]:
                    continue
                shift_y = period[1] if cy >= ny else -period[1]
                cy = cy % ny
            row = (cz * ny + cy) * nx
            for ox in range(3):
                cxx = ix + ox - 1
                shift_x = 0.0
                if cxx < 0 or cxx >= nx:
                    if not periodic[0]:
                        continue
                    shift_x = period[0] if cxx >= nx else -period[0]
                    cxx = cxx % nx
                # a cell wrapped from below lies at the high end: its image is x_j - L (and x_j + L from above)
                for s in range(cell_start[row + cxx], cell_start[row + cxx + 1]):
                    j = order[s]
                    cx_buf[m] = position[j, 0] + shift_x
                    cy_buf[m] = position[j, 1] + shift_y
                    if dim == 3:
                        cz_buf[m] = position[j, 2] + shift_z
                    j_buf[m] = j
                    m += 1
    return m


@nb.njit(cache=True, inline="always")
def _fluid_candidates(kind, m, cx_buf, cy_buf, cz_buf, j_buf, fx_buf, fy_buf, fz_buf, fj_buf):
    """Copy the fluid ones of the first m candidates into the f buffers; returns their number."""
    k = 0
    for q in range(m):
        j = j_buf[q]
        if kind[j] == FLUID:
            fx_buf[k] = cx_buf[q]
            fy_buf[k] = cy_buf[q]
            fz_buf[k] = cz_buf[q]
            fj_buf[k] = j
            k += 1
    return k


@nb.njit(cache=True, inline="always")
def _list_within(xi, yi, zi, i, self_among, m, cx_buf, cy_buf, cz_buf, j_buf, r2_buf, r2max, count_only, counts,
                 start, index):
    """Count (count_only) or write the candidates within the radius of particle i, i itself excluded
    (self_among: i is one of the candidates)."""
    # distances first (a vectorised loop), then the count or the compaction
    for q in range(m):
        dx = xi - cx_buf[q]
        dy = yi - cy_buf[q]
        dz = zi - cz_buf[q]
        r2_buf[q] = dx * dx + dy * dy + dz * dz
    if count_only:
        k = 0
        for q in range(m):
            k += 1 if r2_buf[q] < r2max else 0
        counts[i] = k - 1 if self_among else k  # i is at distance 0 from itself
    else:
        out = start[i]
        for q in range(m):
            j = j_buf[q]
            if r2_buf[q] < r2max and j != i:
                index[out] = j
                out += 1


@nb.njit(cache=True)
def _dormant_walls_last(order, cell, kind, n, n_cells, total, periodic):
    """`order` (rows sorted by cell) with the walls that have no fluid in the 3^dim cells around theirs
    moved after the rest, each part still sorted by cell. Cells are at least a search radius wide, so
    such a wall has no fluid within the radius. `total`: the number of cells."""
    dim = n_cells.shape[0]
    has_fluid = np.zeros(total, dtype=np.int8)
    for i in range(n):
        if kind[i] == FLUID:
            has_fluid[cell[i]] = 1
    wet = np.zeros(total, dtype=np.int8)  # cells with fluid in or around them
    nx = n_cells[0]
    ny = n_cells[1]
    nz = n_cells[2] if dim == 3 else 1
    periodic_z = periodic[2] if dim == 3 else False
    for c in range(total):
        if has_fluid[c] == 0:
            continue
        cx = c % nx
        cy = (c // nx) % ny
        cz = c // (nx * ny)
        for oz in range(-1 if dim == 3 else 0, 2 if dim == 3 else 1):
            z = _wrapped(cz + oz, nz, periodic_z)
            for oy in range(-1, 2):
                y = _wrapped(cy + oy, ny, periodic[1])
                for ox in range(-1, 2):
                    x = _wrapped(cx + ox, nx, periodic[0])
                    if x < 0 or y < 0 or z < 0:
                        continue
                    wet[x + nx * (y + ny * z)] = 1
    out = np.empty(n, dtype=np.int64)
    k = 0
    for s in range(n):
        i = order[s]
        if kind[i] != WALL or wet[cell[i]] == 1:
            out[k] = i
            k += 1
    for s in range(n):
        i = order[s]
        if kind[i] == WALL and wet[cell[i]] == 0:
            out[k] = i
            k += 1
    return out


@nb.njit(cache=True)
def _active_rows(kind, start, n):
    """1 + the last row that is not a wall with an empty row of the list (0 if none)."""
    for i in range(n - 1, -1, -1):
        if kind[i] != WALL or start[i + 1] > start[i]:
            return i + 1
    return 0


@nb.njit(cache=True, inline="always")
def _any_within(xi, yi, zi, m, cx_buf, cy_buf, cz_buf, r2max):
    """Whether any of the first m candidates lies within the radius."""
    for q in range(m):
        dx = xi - cx_buf[q]
        dy = yi - cy_buf[q]
        dz = zi - cz_buf[q]
        if dx * dx + dy * dy + dz * dz < r2max:
            return True
    return False


@nb.njit(cache=True, parallel=True)
def _search(position, kind, n_owned, radius, n_cells, cell_start, order, periodic, period, max_candidates,
            n_chunks, boundary_fluid_only, count_only, counts, start, index):
    """Count the neighbours (within radius, self excluded) of every owned particle into counts, or, with
    count_only False, write them into index[start[i]:start[i+1]]. With boundary_fluid_only the rows of
    wall and reserve particles list only their fluid neighbours."""
    dim = position.shape[1]
    r2max = radius * radius
    total_cells = cell_start.shape[0] - 1
    per_chunk = (total_cells + n_chunks - 1) // n_chunks
    for chunk in nb.prange(n_chunks):
        cx_buf = np.empty(max_candidates)
        cy_buf = np.empty(max_candidates)
        cz_buf = np.zeros(max_candidates)
        j_buf = np.empty(max_candidates, dtype=np.int64)
        r2_buf = np.empty(max_candidates)
        fx_buf = np.empty(max_candidates)
        fy_buf = np.empty(max_candidates)
        fz_buf = np.zeros(max_candidates)
        fj_buf = np.empty(max_candidates, dtype=np.int64)
        for c in range(chunk * per_chunk, min(total_cells, (chunk + 1) * per_chunk)):
            if cell_start[c] == cell_start[c + 1]:
                continue
            m = _collect_candidates(position, c, dim, n_cells, cell_start, order, periodic, period,
                                    cx_buf, cy_buf, cz_buf, j_buf)
            mf = -1  # fluid candidates not gathered yet
            for s in range(cell_start[c], cell_start[c + 1]):
                i = order[s]
                if i >= n_owned:
                    continue
                xi = position[i, 0]
                yi = position[i, 1]
                zi = position[i, 2] if dim == 3 else 0.0
                if kind[i] != FLUID:
                    if mf < 0:
                        mf = _fluid_candidates(kind, m, cx_buf, cy_buf, cz_buf, j_buf, fx_buf, fy_buf, fz_buf,
                                               fj_buf)
                    if boundary_fluid_only or kind[i] == RESERVE:
                        # a wall or reserve row reads only fluid neighbours: among walls far from the fluid
                        # this costs nothing, however many wall particles there are
                        _list_within(xi, yi, zi, i, False, mf, fx_buf, fy_buf, fz_buf, fj_buf, r2_buf, r2max,
                                     count_only, counts, start, index)
                    elif _any_within(xi, yi, zi, mf, fx_buf, fy_buf, fz_buf, r2max):
                        # the stress form reads a wall's velocity gradient, over all its neighbours, but
                        # only through its fluid neighbours: a wall with none in the radius is not read
                        # before the next build, and gets an empty row
                        _list_within(xi, yi, zi, i, True, m, cx_buf, cy_buf, cz_buf, j_buf, r2_buf, r2max,
                                     count_only, counts, start, index)
                else:
                    _list_within(xi, yi, zi, i, True, m, cx_buf, cy_buf, cz_buf, j_buf, r2_buf, r2max, count_only,
                                 counts, start, index)


@nb.njit(cache=True)
def _motion_boxes(position, reference, static, cell, n, box_length, periodic, slot_of_cell, cell_of_slot, low,
                  high, moving):
    """Per build cell that holds particles that can move (not `static`), a slot with the box [low, high] of
    their displacements since the build and whether any of them moved (`moving`). slot_of_cell (-1: no
    slot) must be all -1 on entry. Returns the box of all displacements and the number of slots; a
    particle without a cell or with a non-finite displacement makes that box infinite (the caller
    rebuilds)."""
    dim = position.shape[1]
    all_low = np.full(dim, np.inf)
    all_high = np.full(dim, -np.inf)
    slots = 0
    for i in range(n):
        if static[i]:
            continue  # a wall particle: its cell is flagged static at the build, its displacement is 0
        c = cell[i]
        if c < 0:
            all_low[:] = -np.inf
            all_high[:] = np.inf
            return all_low, all_high, slots
        k = slot_of_cell[c]
        if k < 0:
            k = slots
            slots += 1
            slot_of_cell[c] = k
            cell_of_slot[k] = c
            moving[k] = 0
            for d in range(dim):
                low[k, d] = np.inf
                high[k, d] = -np.inf
        for d in range(dim):
            dx = minimum_image(position[i, d] - reference[i, d], box_length[d], periodic[d])
            if not np.isfinite(dx):
                all_low[:] = -np.inf
                all_high[:] = np.inf
                return all_low, all_high, slots
            if dx != 0.0:
                moving[k] = 1
            low[k, d] = min(low[k, d], dx)
            high[k, d] = max(high[k, d], dx)
            all_low[d] = min(all_low[d], dx)
            all_high[d] = max(all_high[d], dx)
    return all_low, all_high, slots


@nb.njit(cache=True, inline="always")
def _wrapped(c, n, periodic):
    """Cell c of an axis of n cells, wrapped round a periodic axis; -1 beyond the end of an open one."""
    if 0 <= c < n:
        return c
    return c % n if periodic else -1


@nb.njit(cache=True, parallel=True)
def _near_cells_spread(n_cells, periodic, slot_of_cell, cell_of_slot, static_cell, low, high, moving, slots,
                       limit2):
    """How many pairs of cells within two cells of each other (Chebyshev distance, periodic axes wrapped),
    one of them holding a particle that moved, have displacement boxes whose union is wider than
    sqrt(limit2). A cell's box is that of its slot, with the point 0 added where it holds wall particles
    (static_cell). Two cells whose particles all stayed put need no test (their union is the point 0)."""
    dim = low.shape[1]
    nx = n_cells[0]
    ny = n_cells[1]
    nz = n_cells[2] if dim == 3 else 1
    wide = 0
    for k in nb.prange(slots):
        if moving[k] == 0:
            continue
        c = cell_of_slot[k]
        own_static = static_cell[c] != 0
        ix = c % nx
        iy = (c // nx) % ny
        iz = c // (nx * ny)
        for oz in range(-2 if dim == 3 else 0, 3 if dim == 3 else 1):
            cz = _wrapped(iz + oz, nz, dim == 3 and periodic[2])
            if cz < 0:
                continue
            for oy in range(-2, 3):
                cy = _wrapped(iy + oy, ny, periodic[1])
                if cy < 0:
                    continue
                for ox in range(-2, 3):
                    cx = _wrapped(ix + ox, nx, periodic[0])
                    if cx < 0:
                        continue
                    other_cell = (cz * ny + cy) * nx + cx
                    other = slot_of_cell[other_cell]
                    with_zero = own_static or static_cell[other_cell] != 0
                    if other < 0 and not with_zero:
                        continue
                    # two moving cells are tested once, from the first in (z, y, x) offset order
                    before = oz < 0 or (oz == 0 and (oy < 0 or (oy == 0 and ox < 0)))
                    if other >= 0 and moving[other] != 0 and before:
                        continue
                    spread2 = 0.0
                    for d in range(dim):
                        hi = high[k, d]
                        lo = low[k, d]
                        if other >= 0:
                            hi = max(hi, high[other, d])
                            lo = min(lo, low[other, d])
                        if with_zero:
                            hi = max(hi, 0.0)
                            lo = min(lo, 0.0)
                        w = hi - lo
                        spread2 += w * w
                    if spread2 > limit2:
                        wide += 1
    return wide


@nb.njit(cache=True)
def _static_cells(cell, static, n, total_cells):
    """1 for the cells that hold a static row (a wall particle) at the build."""
    flag = np.zeros(total_cells, dtype=np.int8)
    for i in range(n):
        if static[i] and cell[i] >= 0:
            flag[cell[i]] = 1
    return flag


@nb.njit(cache=True)
def _clear_slots(slot_of_cell, cell_of_slot, slots):
    for k in range(slots):
        slot_of_cell[cell_of_slot[k]] = -1


class NeighbourGrid:
    """Geometry of the cell grid: fixed per run (periodic axes span the domain)."""

    def __init__(self, lower, upper, radius, periodic):
        self.lower = np.asarray(lower, dtype=np.float64)
        self.upper = np.asarray(upper, dtype=np.float64)
        self.periodic = np.asarray(periodic, dtype=np.bool_)
        self.radius = float(radius)
        extent = self.upper - self.lower
        n_cells = np.maximum(np.floor(extent / self.radius).astype(np.int64), 1)
        for d in range(len(extent)):
            if self.periodic[d] and n_cells[d] < 3:
                raise ValueError(
                    f"periodic axis {d} is {extent[d]:.6g} m long, shorter than three search radii "
                    f"({3 * self.radius:.6g} m); make the domain longer along it or the spacing finer"
                )
        self.n_cells = n_cells
        self.total_cells = int(np.prod(n_cells))
        self.cell_size = extent / n_cells
        self.box_length = np.where(self.periodic, extent, np.inf)
        # branch-free minimum image for the pair loops: dx -= period * rint(dx * inverse_period),
        # with period 0 on open axes
        self.period = np.where(self.periodic, extent, 0.0)
        self.inverse_period = np.where(self.periodic, 1.0 / extent, 0.0)


class NeighbourList:
    """A Verlet neighbour list for the owned particles."""

    def __init__(self, grid: NeighbourGrid, support: float, skin: float, relative: bool = False,
                 boundary_fluid_only: bool = False, walls_move: bool = False):
        self.grid = grid
        # whether some walls move (block walls with a motion): then no row is taken to stay put
        self.walls_move = walls_move
        self.support = support
        self.skin = skin
        # whether wall and reserve rows list only their fluid neighbours (all their passes read)
        self.boundary_fluid_only = boundary_fluid_only
        # whether needs_rebuild may also apply the relative motion test (one process: every row is owned)
        self.relative = relative
        self._static = np.zeros(0, dtype=np.bool_)  # rows that never move (walls), as of the build
        self._static_cell = None  # cells holding such rows (int8), for the relative motion test
        self._slot_of_cell = None  # relative motion test: per cell its slot (-1: none), per slot its boxes
        self._cell_of_slot = np.zeros(0, dtype=np.int64)
        self._motion_low = np.zeros((0, grid.lower.shape[0]))
        self._motion_high = np.zeros((0, grid.lower.shape[0]))
        self._moving = np.zeros(0, dtype=np.int8)
        self.start = np.zeros(1, dtype=np.int64)
        self.index = np.zeros(0, dtype=np.int32)
        self.active_rows = 0  # rows of the list before its tail of walls with no neighbours (build)
        self.reference_position = None
        self.outside = 0
        self.builds = 0
        self._cell = np.zeros(0, dtype=np.int64)
        self._counts = np.zeros(0, dtype=np.int64)

    def _bin(self, position, kind, n):
        g = self.grid
        if self._cell.shape[0] < position.shape[0]:
            self._cell = np.empty(position.shape[0], dtype=np.int64)
        self.outside = _bin_particles(position, kind, n, g.lower, g.cell_size, g.n_cells, g.periodic, self._cell)
        return _counting_sort(self._cell, n, g.total_cells)

    def spatial_order(self, position, kind, n_owned) -> np.ndarray:
        """Permutation that sorts the first n_owned particles by cell, the walls with no fluid in the cells
        around theirs last (unless walls move): they have empty rows in the list, and the passes skip
        them (`active_rows`)."""
        order = self._bin(position, kind, n_owned)[1]
        if self.walls_move:
            return order
        g = self.grid
        return _dormant_walls_last(order, self._cell, kind, n_owned, g.n_cells, g.total_cells, g.periodic)

    def build(self, position, kind, n_owned):
        g = self.grid
        n = position.shape[0]
        cell_start, order = self._bin(position, kind, n)
        radius = self.support + self.skin
        start = np.zeros(n_owned + 1, dtype=np.int64)
        if self._counts.shape[0] < n_owned:
            self._counts = np.empty(n_owned, dtype=np.int64)
        counts = self._counts[:n_owned]
        counts[:] = 0
        per_cell = int(np.max(np.diff(cell_start))) if g.total_cells else 0
        max_candidates = max(1, 3 ** position.shape[1] * per_cell)
        n_chunks = min(g.total_cells, 16 * nb.get_num_threads())
        _search(position, kind, n_owned, radius, g.n_cells, cell_start, order, g.periodic, g.period,
                max_candidates, n_chunks, self.boundary_fluid_only, True, counts, start, self.index)
        np.cumsum(counts, out=start[1:])
        total = int(start[-1])
        if self.index.shape[0] < total:
            self.index = np.empty(int(total * 1.2) + 16, dtype=np.int32)
        _search(position, kind, n_owned, radius, g.n_cells, cell_start, order, g.periodic, g.period,
                max_candidates, n_chunks, self.boundary_fluid_only, False, counts, start, self.index)
        self.start = start
        # rows from here on are walls with no neighbour in the list: nothing reads them before the next
        # build, and every pass over the particles may stop here (wall rows hold only or also their fluid
        # neighbours, so an empty one has no fluid within the radius; moving walls must still be moved)
        self.active_rows = n_owned if self.walls_move else int(_active_rows(kind, start, n_owned))
        if self.reference_position is None or self.reference_position.shape != position.shape:
            self.reference_position = np.empty_like(position)
        np.copyto(self.reference_position, position)
        # walls never move (unless some do): the displacement tests skip their rows (relative test: their
        # cells hold the point 0)
        self._static = (kind == WALL) if not self.walls_move else np.zeros(n, dtype=np.bool_)
        self._static_cell = None  # made when the relative test first needs it
        self.builds += 1

    def displacement_extent(self, position) -> tuple[float, np.ndarray]:
        """(largest distance, box) of the displacements (owned or halo rows) since the build, in one pass:
        the box holds per axis the lowest and highest displacement, 0 included, as [low.., high..]. Both
        are infinite when there is no list for these rows."""
        dim = position.shape[1]
        if self.reference_position is None or self.reference_position.shape != position.shape:
            return math.inf, np.concatenate([np.full(dim, -math.inf), np.full(dim, math.inf)])
        extent = _displacement_extent(position, self.reference_position, self._static, self.grid.box_length,
                                      self.grid.periodic)
        return float(extent[0]), extent[1:]

    def within_box(self, position, low, high) -> bool:
        """Whether every row's displacement since the build lies in [low, high] per axis."""
        if self.reference_position is None or self.reference_position.shape != position.shape:
            return False
        return _within_box(position, self.reference_position, self._static, self.grid.box_length,
                           self.grid.periodic, low, high)

    def needs_rebuild(self, position, n_owned) -> bool:
        if (self.reference_position is None or self.reference_position.shape != position.shape
                or self.start.shape[0] != n_owned + 1):
            return True
        if _max_displacement(position, self.reference_position, self._static, self.grid.box_length,
                             self.grid.periodic) <= 0.5 * self.skin:
            return False
        return not (self.relative and n_owned == position.shape[0] and self.relative_motion_within(position))

    def relative_motion_within(self, position) -> bool:
        """Whether the relative motion since the build leaves every pair the list omits outside the support.

        A pair left out was at least R = support + skin apart at the build and is now at least that minus
        |d_i - d_j|, with d the displacements since then. Binned at the build into cells at least R wide:
        - pairs whose cells are within two cells of each other (Chebyshev distance, 5^dim cells) have
          |d_i - d_j| no larger than the diagonal of the union of their cells' displacement boxes, which
          must not exceed the skin;
        - every other pair was at least two cell widths apart, so the diagonal of the box of all
          displacements must not exceed 2 w_min - support (w_min: the narrowest cell width).
        A particle outside the grid was binned into the nearest border cell: it is further from every
        other cell than its cell says, so both bounds still hold. Valid only where every row is owned
        (one process): under MPI a rank does not see the displacements of rows beyond its halo."""
        g = self.grid
        n, dim = position.shape
        if self._slot_of_cell is None:
            self._slot_of_cell = np.full(g.total_cells, -1, dtype=np.int32)
        if self._cell_of_slot.shape[0] < n:
            self._cell_of_slot = np.empty(n, dtype=np.int64)
            self._motion_low = np.empty((n, dim))
            self._motion_high = np.empty((n, dim))
            self._moving = np.empty(n, dtype=np.int8)
        all_low, all_high, slots = _motion_boxes(position, self.reference_position, self._static, self._cell, n,
                                                 g.box_length, g.periodic, self._slot_of_cell, self._cell_of_slot,
                                                 self._motion_low, self._motion_high, self._moving)
        try:
            far_limit = 2.0 * float(np.min(g.cell_size)) - self.support
            if not float(np.sum((all_high - all_low) ** 2)) <= far_limit * far_limit:
                return False
            if self._static_cell is None:
                self._static_cell = _static_cells(self._cell, self._static, n, g.total_cells)
            return _near_cells_spread(g.n_cells, g.periodic, self._slot_of_cell, self._cell_of_slot,
                                      self._static_cell, self._motion_low, self._motion_high, self._moving, slots,
                                      self.skin * self.skin) == 0
        finally:
            _clear_slots(self._slot_of_cell, self._cell_of_slot, slots)

    @property
    def pairs(self) -> int:
        return int(self.start[-1])

    def nbytes(self) -> int:
        arrays = [self.start, self.index, self._cell, self._counts, self._static]
        if self._static_cell is not None:
            arrays.append(self._static_cell)
        if self._slot_of_cell is not None:
            arrays += [self._slot_of_cell, self._cell_of_slot, self._motion_low, self._motion_high, self._moving]
        if self.reference_position is not None:
            arrays.append(self.reference_position)
        return sum(a.nbytes for a in arrays)


@nb.njit(cache=True)
def _displacement_extent(position, reference, static, box_length, periodic):
    """[largest distance, low_0.., high_0..]: the largest displacement from `reference` of the rows not
    `static` and per axis the lowest and highest one, with 0 in the box (the static rows' displacement)
    (serial, one pass, one small allocation)."""
    n, dim = position.shape
    extent = np.zeros(1 + 2 * dim)
    worst = 0.0
    for i in range(n):
        if static[i]:
            continue
        r2 = 0.0
        for d in range(dim):
            dx = minimum_image(position[i, d] - reference[i, d], box_length[d], periodic[d])
            r2 += dx * dx
            extent[1 + d] = min(extent[1 + d], dx)
            extent[1 + dim + d] = max(extent[1 + dim + d], dx)
        worst = max(worst, r2)
    extent[0] = np.sqrt(worst)
    return extent


@nb.njit(cache=True)
def _within_box(position, reference, static, box_length, periodic, low, high):
    """Whether every row's displacement from `reference` lies in the box [low, high] per axis."""
    n, dim = position.shape
    for i in range(n):
        if static[i]:
            continue
        for d in range(dim):
            dx = minimum_image(position[i, d] - reference[i, d], box_length[d], periodic[d])
            if dx < low[d] or dx > high[d]:
                return False
    return True


@nb.njit(cache=True)
def _max_displacement(position, reference, static, box_length, periodic):
    """Largest distance any particle not `static` (walls) moved from `reference` (serial, no allocation)."""
    n, dim = position.shape
    worst = 0.0
    for i in range(n):
        if static[i]:
            continue
        r2 = 0.0
        for d in range(dim):
            dx = minimum_image(position[i, d] - reference[i, d], box_length[d], periodic[d])
            r2 += dx * dx
        worst = max(worst, r2)
    return np.sqrt(worst)
