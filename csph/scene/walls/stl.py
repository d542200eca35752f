"""STL walls (3D): a mould holding the fluid inside a closed triangulated surface, or an obstacle
keeping it outside; the surface, its inside test and its wall particles are csph.scene.stl's."""

from __future__ import annotations

import numpy as np

from csph.case.derived import wall_layer_count
from csph.scene.stl import read_surface, stl_fluid_side, stl_wall_particles
from csph.scene.walls.base import WallGeometry


class StlGeometry(WallGeometry):
    type = "stl"
    cuts_fluid = True
    enclosing_rank = 0

    @classmethod
    def cavity_rank(cls, spec):
        return cls.enclosing_rank if spec.fluid == "inside" else None

    def __init__(self, case, index, surface=None):
        super().__init__(case, index, surface)
        self.surface = surface if surface is not None else read_surface(self.spec, index, self.d0)

    def bounds(self):
        return self.surface.vertices.min(axis=0), self.surface.vertices.max(axis=0)

    def holds(self):
        return self.bounds() if self.spec.fluid == "inside" else None

    def particles(self, layers, region):
        return stl_wall_particles(self.surface, self.spec.fluid, self.d0, layers), self.d0**3

    def clear(self, points, region):
        return stl_fluid_side(points, self.surface, self.spec.fluid)

    def _side(self, points, tol, want_solid):
        """Points on the solid side by more than `tol` (want_solid), or on the fluid side within `tol` of
        the surface (not want_solid), probing +-|tol| along each axis."""
        dim = points.shape[1]
        fluid_side = stl_fluid_side(points, self.surface, self.spec.fluid)
        if tol != 0 and len(points):
            # tol > 0: a solid point is on the fluid side after all if a probe is; tol < 0: a fluid point
            # is not if a probe is solid. Only those undecided points are probed.
            undecided = np.flatnonzero(~fluid_side if tol > 0 else fluid_side)
            if len(undecided):
                offsets = abs(tol) * np.concatenate([np.eye(dim), -np.eye(dim)])
                probes = (points[undecided, None, :] + offsets[None, :, :]).reshape(-1, dim)
                probed = stl_fluid_side(probes, self.surface, self.spec.fluid).reshape(len(undecided), 2 * dim)
                fluid_side[undecided] = probed.any(axis=1) if tol > 0 else probed.all(axis=1)
        return ~fluid_side if want_solid else fluid_side

    def solid_side(self, points, tol, region, time=0.0):
        return self._side(points, tol, want_solid=True)

    def reflect(self, points, region):
        """Through the nearest point of the surface (a facet's, an edge's or a vertex's): 2 q - x."""
        from csph.scene.stl_columns import closest_surface_points

        # every wall particle lies within `layers` lattice steps of the fluid side (stl_wall_particles)
        reach = 2.0 * (wall_layer_count(self.case) + 1) * self.d0
        nearest = closest_surface_points(np.ascontiguousarray(points, dtype=np.float64), self.surface.vertices,
                                         self.surface.faces, float(reach))
        return 2.0 * nearest - points

    def encloses(self, points, tol, region, solid=None):
        """The mould's inside: the complement of its solid side (`solid`, where given)."""
        return ~solid if solid is not None else self._side(points, tol, want_solid=False)

    def cavity_volume(self):
        return self.surface.volume

    @classmethod
    def summary(cls, spec, dim):
        return f"stl {spec.file}, fluid {spec.fluid}"


GEOMETRY = StlGeometry
