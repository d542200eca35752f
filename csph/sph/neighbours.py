"""Cell-linked-list neighbour search with optional periodic axes.

Particles are binned into cells at least as wide as the search radius; each
particle's neighbours are gathered from the 3^dim surrounding cells into a
compressed list (`start`, `index`): the neighbours of i are
index[start[i]:start[i+1]], i itself excluded. The list is built for the
first `n_owned` particles and may point at any particle, halo copies included,
so pair loops read halos but write only owned particles.

The search radius is the kernel support plus a skin; the list stays valid
while no particle has moved more than half the skin since it was built
(Verlet list), and the pair loops test r < 2h themselves.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def minimum_image(dx: float, length: float, periodic: bool) -> float:
    if periodic:
        if dx > 0.5 * length:
            return dx - length
        if dx < -0.5 * length:
            return dx + length
    return dx


@nb.njit(cache=True)
def _bin_particles(position, lower, cell_size, n_cells, periodic):
    """Cell coordinates of every particle (clamped into the grid) and the count outside it."""
    n, dim = position.shape
    cell_coord = np.empty((n, dim), dtype=np.int64)
    outside = 0
    for i in range(n):
        out = False
        for d in range(dim):
            c = int(np.floor((position[i, d] - lower[d]) / cell_size[d]))
            if periodic[d]:
                c = c % n_cells[d]
            elif c < 0:
                c = 0
                out = True
            elif c >= n_cells[d]:
                c = n_cells[d] - 1
                out = True
            cell_coord[i, d] = c
        if out:
            outside += 1
    return cell_coord, outside


@nb.njit(cache=True)
def _sort_by_cell(cell_coord, n_cells):
    n, dim = cell_coord.shape
    total = 1
    for d in range(dim):
        total *= n_cells[d]
    cell = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = 0
        for d in range(dim - 1, -1, -1):
            c = c * n_cells[d] + cell_coord[i, d]
        cell[i] = c
    cell_start = np.zeros(total + 1, dtype=np.int64)
    for i in range(n):
        cell_start[cell[i] + 1] += 1
    for c in range(total):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        order[fill[cell[i]]] = i
        fill[cell[i]] += 1
    return cell_start, order


@nb.njit(cache=True, parallel=True)
def _gather(position, n_owned, radius, cell_coord, n_cells, cell_start, order, box_length, periodic, start, index, count_only):
    dim = position.shape[1]
    r2max = radius * radius
    offsets = 3 ** dim
    counts = np.zeros(n_owned, dtype=np.int64)
    for i in nb.prange(n_owned):
        k = 0
        pos_out = start[i]
        for o in range(offsets):
            # decode the offset o into (-1, 0, 1) per axis and find the neighbouring cell
            code = o
            c = 0
            valid = True
            stride = 1
            for d in range(dim):
                off = code % 3 - 1
                code //= 3
                cd = cell_coord[i, d] + off
                if periodic[d]:
                    cd = cd % n_cells[d]
                elif cd < 0 or cd >= n_cells[d]:
                    valid = False
                    break
                c += cd * stride
                stride *= n_cells[d]
            if not valid:
                continue
            for s in range(cell_start[c], cell_start[c + 1]):
                j = order[s]
                if j == i:
                    continue
                r2 = 0.0
                for d in range(dim):
                    dx = minimum_image(position[i, d] - position[j, d], box_length[d], periodic[d])
                    r2 += dx * dx
                if r2 < r2max:
                    if not count_only:
                        index[pos_out + k] = j
                    k += 1
        counts[i] = k
    return counts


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
        self.cell_size = extent / n_cells
        self.box_length = np.where(self.periodic, extent, np.inf)


class NeighbourList:
    """A Verlet neighbour list for the owned particles."""

    def __init__(self, grid: NeighbourGrid, support: float, skin: float):
        self.grid = grid
        self.support = support
        self.skin = skin
        self.start = np.zeros(1, dtype=np.int64)
        self.index = np.zeros(0, dtype=np.int32)
        self.reference_position = None
        self.outside = 0
        self.builds = 0

    def build(self, position, n_owned):
        g = self.grid
        cell_coord, self.outside = _bin_particles(position, g.lower, g.cell_size, g.n_cells, g.periodic)
        cell_start, order = _sort_by_cell(cell_coord, g.n_cells)
        radius = self.support + self.skin
        start = np.zeros(n_owned + 1, dtype=np.int64)
        counts = _gather(position, n_owned, radius, cell_coord, g.n_cells, cell_start, order,
                         g.box_length, g.periodic, start, self.index, True)
        np.cumsum(counts, out=start[1:])
        total = int(start[-1])
        if self.index.shape[0] < total:
            self.index = np.empty(int(total * 1.2) + 16, dtype=np.int32)
        _gather(position, n_owned, radius, cell_coord, g.n_cells, cell_start, order,
                g.box_length, g.periodic, start, self.index, False)
        self.start = start
        if self.reference_position is None or self.reference_position.shape != position.shape:
            self.reference_position = np.empty_like(position)
        np.copyto(self.reference_position, position)
        self.builds += 1

    def needs_rebuild(self, position) -> bool:
        if self.reference_position is None or self.reference_position.shape != position.shape:
            return True
        return _max_displacement(position, self.reference_position, self.grid.box_length,
                                 self.grid.periodic) > 0.5 * self.skin

    def update(self, position, n_owned) -> bool:
        if self.needs_rebuild(position) or self.start.shape[0] != n_owned + 1:
            self.build(position, n_owned)
            return True
        return False

    @property
    def pairs(self) -> int:
        return int(self.start[-1])


@nb.njit(cache=True)
def _max_displacement(position, reference, box_length, periodic):
    """Largest distance any particle moved from `reference` (serial, no allocation)."""
    n, dim = position.shape
    worst = 0.0
    for i in range(n):
        r2 = 0.0
        for d in range(dim):
            dx = minimum_image(position[i, d] - reference[i, d], box_length[d], periodic[d])
            r2 += dx * dx
        worst = max(worst, r2)
    return np.sqrt(worst)
