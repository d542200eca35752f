"""Block walls: a solid axis-aligned block filled with wall particles, the fluid outside it; it may move."""

from __future__ import annotations

import numpy as np

from csph.case.derived import motion_displacement
from csph.scene.walls.base import WallGeometry, fmt, grid, lattice_1d


class BlockGeometry(WallGeometry):
    type = "block"
    cuts_fluid = True
    overlap_is_error = True

    def bounds(self):
        return self.spec.min, self.spec.max

    @property
    def motion(self):
        return self.spec.motion

    def particles(self, layers, region):
        """The d0 lattice filling the block from its lower corner, each particle a d0^dim cell of wall."""
        pts = grid([lattice_1d(lo, hi, self.d0) for lo, hi in zip(self.spec.min, self.spec.max)])
        return region.wrap(pts), self.d0**self.dim

    def clear(self, points, region):
        """Outside the block and at least d0/2 (less a rounding margin) from it."""
        reach = 0.5 * self.d0 * (1 - 1e-6)
        inside = np.ones(len(points), dtype=bool)
        for a, (lo, hi) in enumerate(zip(self.spec.min, self.spec.max)):
            inside &= (points[:, a] > lo - reach) & (points[:, a] < hi + reach)
        return ~inside

    def overlap_error(self, block_index, count, lattice):
        j, w = block_index, self.spec
        b = self.case.fluid_blocks[j]
        d0, dim = self.d0, self.dim
        lo = [max(b.min[a], w.min[a]) for a in range(dim)]
        hi = [min(b.max[a], w.max[a]) for a in range(dim)]
        # the one cut of the fluid block that clears the solid and keeps the most of it
        cuts = []
        for a in range(dim):
            if w.min[a] > b.min[a]:
                cuts.append(((w.min[a] - b.min[a]) / (b.max[a] - b.min[a]), f"fluid_blocks.{j}.max.{a} = {w.min[a]:.6g}"))
            if w.max[a] < b.max[a]:
                cuts.append(((b.max[a] - w.max[a]) / (b.max[a] - b.min[a]), f"fluid_blocks.{j}.min.{a} = {w.max[a]:.6g}"))
        hint = f", e.g. set {max(cuts)[1]}," if cuts else ""
        return (f"fluid_blocks.{j}: the fluid block overlaps the solid {self.describe()} on "
                f"[{', '.join(f'{x:.6g}' for x in lo)}] to [{', '.join(f'{x:.6g}' for x in hi)}]: {count} of its "
                f"{lattice} lattice points lie inside the solid or nearer than d0/2 = {0.5 * d0:.4g} m to it, where "
                f"they cannot be, so the fluid would not be the block given; let the fluid block end at the solid's "
                f"surface (touching it is fine){hint} or split it into blocks around the solid")

    def reflect(self, points, region):
        """Across the block's nearest face (where it starts; its particles carry the offset as it moves); a
        block spanning a periodic axis has no faces along it."""
        w = self.spec
        mirrored = np.array(points, dtype=float)
        best = np.full(len(mirrored), np.inf)
        axis = np.full(len(mirrored), -1)
        target = np.zeros(len(mirrored))
        for a in range(self.dim):
            lo, hi = w.min[a], w.max[a]
            if region.periodic[a] and hi - lo >= (region.upper[a] - region.lower[a]) * (1 - 1e-9):
                continue
            for face in (lo, hi):
                gap = np.abs(mirrored[:, a] - face)
                nearer = gap < best
                best[nearer], axis[nearer], target[nearer] = gap[nearer], a, face
        for a in range(self.dim):
            rows = axis == a
            mirrored[rows, a] = 2.0 * target[rows] - mirrored[rows, a]
        return mirrored

    def solid_side(self, points, tol, region, time=0.0):
        """Inside the block where it is at `time`, across a periodic boundary too."""
        w, x = self.spec, points
        shift = motion_displacement(w.motion, 0.0, time) if w.motion is not None else np.zeros(self.dim)
        inside = np.ones(len(x), dtype=bool)
        for a in range(self.dim):
            lo, hi = w.min[a] + shift[a], w.max[a] + shift[a]
            if region.periodic[a]:
                length = region.upper[a] - region.lower[a]
                rel = np.mod(x[:, a] - (lo + tol), length)
                inside &= rel < (hi - lo) - 2 * tol
            else:
                inside &= (x[:, a] > lo + tol) & (x[:, a] < hi - tol)
        return inside

    @classmethod
    def summary(cls, spec, dim):
        return f"block {fmt(spec.min)} to {fmt(spec.max)}"


GEOMETRY = BlockGeometry
