"""Plane walls: an axis-aligned plane spanning the region; the fluid is on the side its normal points to."""

from __future__ import annotations

import numpy as np

from csph.scene.walls.base import WallGeometry, fmt, grid, lattice_1d


class PlaneGeometry(WallGeometry):
    type = "plane"

    @property
    def _axis(self) -> int:
        return int(np.argmax(np.abs(self.spec.normal)))

    def bounds(self):
        return self.spec.point, self.spec.point

    def clip(self, lower, upper):
        a = self._axis
        if self.spec.normal[a] > 0:
            lower[a] = max(lower[a], self.spec.point[a])
        else:
            upper[a] = min(upper[a], self.spec.point[a])

    def particles(self, layers, region):
        """`layers` behind the plane, `spacing_across` d0 apart, on the d0 lattice of the region along
        the tangential axes."""
        across = self.case.wall_particles.spacing_across * self.d0
        normal = np.asarray(self.spec.normal, float)
        a = int(np.argmax(np.abs(normal)))
        depth = (np.arange(layers) + 0.5) * across
        coord_a = self.spec.point[a] - normal[a] * depth
        axes_points = [coord_a if b == a else lattice_1d(region.lower[b], region.upper[b], self.d0)
                       for b in range(self.dim)]
        return grid(axes_points), across * self.d0 ** (self.dim - 1)

    def reflect(self, points, region):
        a = self._axis
        mirrored = np.array(points, dtype=float)
        mirrored[:, a] = 2.0 * self.spec.point[a] - mirrored[:, a]
        return mirrored

    def solid_side(self, points, tol, region, time=0.0):
        a = self._axis
        return np.sign(self.spec.normal[a]) * (points[:, a] - self.spec.point[a]) < -tol

    @classmethod
    def summary(cls, spec, dim):
        return f"plane through {fmt(spec.point)}, normal {fmt(spec.normal)}"


GEOMETRY = PlaneGeometry
