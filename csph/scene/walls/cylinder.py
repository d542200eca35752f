"""Cylinder walls: a circle in 2D, a cylinder of any axis in 3D, holding the fluid inside (a round
container, with end walls at its closed ends) or keeping it outside (an obstacle, without end walls).
The particles lie on concentric rings (csph.scene.curved)."""

from __future__ import annotations

import math

import numpy as np

from csph.case.geometry import cylinder_bounds
from csph.scene.curved import axial_radial, axis_frame, clear_of_cylinder, cylinder_wall_particles
from csph.scene.walls.base import WallGeometry, fmt


class CylinderGeometry(WallGeometry):
    type = "cylinder"
    cuts_fluid = True
    enclosing_rank = 2

    @classmethod
    def cavity_rank(cls, spec):
        return cls.enclosing_rank if spec.fluid == "inside" else None

    def __init__(self, case, index, surface=None):
        super().__init__(case, index, surface)

    def bounds(self):
        return cylinder_bounds(self.spec, self.dim)

    def holds(self):
        return cylinder_bounds(self.spec, self.dim) if self.spec.fluid == "inside" else None

    def particles(self, layers, region):
        wp = self.case.wall_particles
        pos, volume = cylinder_wall_particles(self.spec, self.dim, self.d0, wp.spacing_across * self.d0,
                                              wp.spacing_along_curved * self.d0, layers)
        return region.wrap(pos), volume

    def clear(self, points, region):
        return clear_of_cylinder(points, self.spec, self.dim, self.d0, region.lower, region.upper, region.periodic)

    def reflect(self, points, region):
        """Radially across the curved surface (r -> 2 R - r) where the point lies on its solid side, and
        across each closed end it lies beyond (a container's)."""
        w, dim = self.spec, self.dim
        centre = np.asarray(w.centre, dtype=float)
        rel = region.nearest(np.array(points, dtype=float) - centre)
        if dim == 2:
            axis = np.zeros(dim)
            z = np.zeros(len(rel))
        else:
            axis, _, _ = axis_frame(w.axis if w.axis is not None else [0.0, 0.0, 1.0])
            z = rel @ axis
        radial = rel - z[:, None] * axis
        r = np.sqrt((radial**2).sum(axis=1))
        across = (r > w.radius) if w.fluid == "inside" else (r < w.radius) & (r > 0.0)
        scale = np.ones(len(r))
        scale[across] = (2.0 * w.radius - r[across]) / r[across]
        if w.fluid == "inside" and dim == 3:
            below, above = z < 0.0, z > w.height
            if "base" not in w.open:
                z = np.where(below, -z, z)
            if "top" not in w.open:
                z = np.where(above, 2.0 * w.height - z, z)
        return centre + z[:, None] * axis + radial * scale[:, None]

    def solid_side(self, points, tol, region, time=0.0):
        """Inside an obstacle (within its span); outside a container within its span, or beyond a closed
        end (fluid may sit above an open cup)."""
        w, dim = self.spec, self.dim
        z, r = axial_radial(points, w, dim, region.lower, region.upper, region.periodic)
        if w.fluid == "outside":
            span = np.ones(len(points), dtype=bool) if dim == 2 else (z > tol) & (z < w.height - tol)
            return span & (r < w.radius - tol)
        span = np.ones(len(points), dtype=bool) if dim == 2 else (z >= 0.0) & (z <= w.height)
        out = span & (r > w.radius + tol)
        if dim == 3:
            beyond_ends = ((z < -tol) & ("base" not in w.open)) | ((z > w.height + tol) & ("top" not in w.open))
            out |= (r <= w.radius) & beyond_ends
        return out

    def encloses(self, points, tol, region, solid=None):
        z, r = axial_radial(points, self.spec, self.dim, region.lower, region.upper, region.periodic)
        inside = r <= self.spec.radius + tol
        if self.dim == 3:
            inside &= (z >= -tol) & (z <= self.spec.height + tol)
        return inside

    def _volume(self) -> float:
        return math.pi * self.spec.radius**2 * (self.spec.height if self.dim == 3 else 1.0)

    def cavity_volume(self):
        return self._volume()

    def solid_volume(self):
        return self._volume() if self.spec.fluid == "outside" else 0.0

    @classmethod
    def summary(cls, spec, dim):
        w = spec
        text = f"cylinder of radius {w.radius:.6g} about {fmt(w.centre)}, fluid {w.fluid}"
        if dim == 3:
            text += f", height {w.height:.6g}" + (f", open {' '.join(w.open)}" if w.open else "")
        return text


GEOMETRY = CylinderGeometry
