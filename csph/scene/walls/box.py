"""Box walls: a box whose inside holds the fluid; wall layers lie outside its closed faces."""

from __future__ import annotations

import math

import numpy as np

from csph.scene.walls.base import WallGeometry, fmt, grid, lattice_1d

AXES = "xyz"


class BoxGeometry(WallGeometry):
    type = "box"
    enclosing_rank = 1

    def bounds(self):
        return self.spec.min, self.spec.max

    def holds(self):
        return np.asarray(self.spec.min, float), np.asarray(self.spec.max, float)

    def particles(self, layers, region):
        """Each closed face's layers on the d0 lattice of the box, `spacing_across` d0 apart; the corners
        and edges belong to the face of the lowest axis, so no two faces fill the same corner."""
        case, dim, d0 = self.case, self.dim, self.d0
        across = case.wall_particles.spacing_across * d0
        thickness = layers * across
        lo = np.asarray(self.spec.min, float)
        hi = np.asarray(self.spec.max, float)
        open_faces = set(self.spec.open)
        closed = {(a, side) for a in range(dim) for side in (-1, 1)
                  if f"{'-' if side < 0 else '+'}{AXES[a]}" not in open_faces}
        blocks = []
        for a, side in sorted(closed):
            depth = (np.arange(layers) + 0.5) * across
            coord_a = lo[a] - depth if side < 0 else hi[a] + depth
            axes_points = []
            for b in range(dim):
                if b == a:
                    axes_points.append(coord_a)
                    continue
                pts = lattice_1d(lo[b], hi[b], d0)
                if b > a:
                    n_ext = max(1, math.ceil(thickness / d0 - 1e-9))
                    ext = (np.arange(n_ext) + 0.5) * d0
                    if (b, -1) in closed:
                        pts = np.concatenate([lo[b] - ext[::-1], pts])
                    if (b, 1) in closed:
                        pts = np.concatenate([pts, hi[b] + ext])
                axes_points.append(pts)
            blocks.append(grid(axes_points))
        pos = np.concatenate(blocks) if blocks else np.zeros((0, dim))
        return pos, across * d0 ** (dim - 1)

    def reflect(self, points, region):
        """Across each closed face the point lies beyond (a corner's particle through the corner)."""
        w = self.spec
        mirrored = np.array(points, dtype=float)
        for a in range(self.dim):
            if f"-{AXES[a]}" not in w.open:
                below = mirrored[:, a] < w.min[a]
                mirrored[below, a] = 2.0 * w.min[a] - mirrored[below, a]
            if f"+{AXES[a]}" not in w.open:
                above = mirrored[:, a] > w.max[a]
                mirrored[above, a] = 2.0 * w.max[a] - mirrored[above, a]
        return mirrored

    def solid_side(self, points, tol, region, time=0.0):
        """Beyond a closed face, within the face's span; open faces bound nothing."""
        w, x = self.spec, points
        out = np.zeros(len(x), dtype=bool)
        for a in range(self.dim):
            inside_span = np.ones(len(x), dtype=bool)
            for b in range(self.dim):
                if b != a:
                    inside_span &= (x[:, b] >= w.min[b]) & (x[:, b] <= w.max[b])
            if f"-{AXES[a]}" not in w.open:
                out |= inside_span & (x[:, a] < w.min[a] - tol)
            if f"+{AXES[a]}" not in w.open:
                out |= inside_span & (x[:, a] > w.max[a] + tol)
        return out

    def encloses(self, points, tol, region, solid=None):
        """Inside the box, open faces included as bounds (fluid above an open top is not in the box)."""
        inside = np.ones(len(points), dtype=bool)
        for a in range(self.dim):
            inside &= (points[:, a] >= self.spec.min[a] - tol) & (points[:, a] <= self.spec.max[a] + tol)
        return inside

    def cavity_volume(self):
        return math.prod(hi - lo for lo, hi in zip(self.spec.min, self.spec.max))

    @classmethod
    def summary(cls, spec, dim):
        text = f"box {fmt(spec.min)} to {fmt(spec.max)}"
        return text + (f", open {' '.join(spec.open)}" if spec.open else "")


GEOMETRY = BoxGeometry
