"""Sphere walls (3D): a solid sphere in the flow, the fluid outside it.

The wall particles fill the shell `layers` x spacing_across deep inside the surface (down to the centre
where the sphere is thinner than that), in bands of equal width with one spherical shell of particles at
the middle of each. A shell of radius r carries rings of latitude at the middles of equal polar bands,
ceil(pi r / along) of them, each ring ceil(2 pi r sin(theta) / along) particles (so that no gap along a
meridian or a ring exceeds `along` = spacing_along_curved x d0), every other ring turned by half a gap.
Each particle carries its share of its band's volume, in proportion to the area of its polar zone, so the
particle volumes add up to the shell's volume exactly, however the counts round.
"""

from __future__ import annotations

import math

import numpy as np

from csph.scene.walls.base import WallGeometry, fmt


def sphere_shells(outer: float, inner: float, band: float, along: float):
    """Shell particles filling inner < r < outer about the origin: (positions (n, 3), volumes (n,)).

    band: the target radial width of each shell's band [m] (the count of bands rounds
    (outer - inner) / band); along: the largest spacing along a shell [m]. A band that reaches the
    centre with a single particle puts it at the centre."""
    width = outer - inner
    n_bands = max(1, int(round(width / band)))
    w = width / n_bands
    points, volumes = [], []
    for k in range(n_bands):
        r_out = outer - k * w
        r_in = r_out - w
        r = 0.5 * (r_out + r_in)
        band_volume = 4.0 / 3.0 * math.pi * (r_out**3 - r_in**3)
        n_theta = max(1, math.ceil(math.pi * r / along - 1e-9))
        edges = np.cos(np.linspace(0.0, math.pi, n_theta + 1))
        for i in range(n_theta):
            theta = (i + 0.5) * math.pi / n_theta
            zone = 0.5 * (edges[i] - edges[i + 1])  # the ring's share of the shell's area
            count = max(1, math.ceil(2.0 * math.pi * r * math.sin(theta) / along - 1e-9))
            if n_theta == 1 and count == 1 and r_in <= 0.0:
                points.append(np.zeros((1, 3)))
                volumes.append(np.array([band_volume]))
                continue
            phi = (0.5 * ((i + k) % 2) + np.arange(count)) * 2.0 * math.pi / count
            ring = np.stack([r * math.sin(theta) * np.cos(phi), r * math.sin(theta) * np.sin(phi),
                             np.full(count, r * math.cos(theta))], axis=1)
            points.append(ring)
            volumes.append(np.full(count, band_volume * zone / count))
    return np.concatenate(points), np.concatenate(volumes)


class SphereGeometry(WallGeometry):
    type = "sphere"
    cuts_fluid = True

    @property
    def _centre(self) -> np.ndarray:
        return np.asarray(self.spec.centre, dtype=float)

    def _distance(self, points: np.ndarray, region) -> np.ndarray:
        """Distance of each point from the centre, to its nearest periodic image."""
        rel = region.nearest(points - self._centre)
        return np.sqrt((rel**2).sum(axis=1))

    def bounds(self):
        return self._centre - self.spec.radius, self._centre + self.spec.radius

    def particles(self, layers, region):
        wp = self.case.wall_particles
        across = wp.spacing_across * self.d0
        inner = max(0.0, self.spec.radius - layers * across)
        pos, volume = sphere_shells(self.spec.radius, inner, across, wp.spacing_along_curved * self.d0)
        return region.wrap(self._centre + pos), volume

    def clear(self, points, region):
        return self._distance(points, region) >= self.spec.radius + 0.5 * self.d0 * (1.0 - 1e-6)

    def solid_side(self, points, tol, region, time=0.0):
        return self._distance(points, region) < self.spec.radius - tol

    def reflect(self, points, region):
        """Radially across the surface, r -> 2 R - r (the centre itself stays)."""
        rel = region.nearest(np.array(points, dtype=float) - self._centre)
        r = np.sqrt((rel**2).sum(axis=1))
        scale = np.ones(len(r))
        inside = (r < self.spec.radius) & (r > 0.0)
        scale[inside] = (2.0 * self.spec.radius - r[inside]) / r[inside]
        return self._centre + rel * scale[:, None]

    def solid_volume(self):
        return 4.0 / 3.0 * math.pi * self.spec.radius**3

    @classmethod
    def summary(cls, spec, dim):
        return f"sphere of radius {spec.radius:.6g} about {fmt(spec.centre)}"


GEOMETRY = SphereGeometry
