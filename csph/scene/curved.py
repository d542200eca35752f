"""Curved geometry: concentric-ring particle sets, cylinder walls and the fluid clearance they impose.

Rings partition an annulus into bands of equal width, one ring of particles at the middle of each
band; every particle carries its band's area divided by the ring's particle count, so the particle
volumes add up to the region's area exactly, however the count rounds (paper 3.5.1: "concentric
circumferences d0 apart").
"""

from __future__ import annotations

import math

import numpy as np

from csph.case.geometry import axis_frame, cylinder_bounds  # noqa: F401  (re-exported)


def annulus_rings(outer: float, inner: float, band: float, along: float, stagger: bool = True):
    """Ring particles filling inner < r < outer in the plane.

    band: the target radial width of each band [m] (the count of bands rounds (outer - inner) / band);
    along: the largest spacing along a ring [m] (counts round up, so no gap exceeds it).
    Returns (radius, angle, area) per particle; the innermost band of a full disc is a ring at half
    its width, at least one particle (a single one sits at the centre).
    """
    width = outer - inner
    n_bands = max(1, int(round(width / band)))
    w = width / n_bands
    radii, angles, areas = [], [], []
    for k in range(n_bands):
        r_out = outer - k * w
        r_in = r_out - w
        r = 0.5 * (r_out + r_in)
        band_area = math.pi * (r_out**2 - r_in**2)
        count = max(1, math.ceil(2.0 * math.pi * r / along - 1e-9))
        if inner <= 0.0 and k == n_bands - 1:
            # the central disc: rounding to nearest keeps its particles near the area of the others
            count = max(1, int(round(2.0 * math.pi * r / along)))
        if count == 1:
            radii.append(0.0 if r_in <= 0.0 else r)
            angles.append(0.0)
        else:
            offset = (0.5 * (k % 2) if stagger else 0.0) * 2.0 * math.pi / count
            radii.extend([r] * count)
            angles.extend(offset + 2.0 * math.pi * np.arange(count) / count)
        areas.extend([band_area / count] * count)
    return np.asarray(radii), np.asarray(angles), np.asarray(areas)


def _lattice_1d(lo: float, hi: float, step: float) -> np.ndarray:
    n = max(1, int(round((hi - lo) / step)))
    return lo + (np.arange(n) + 0.5) * step


def cylinder_wall_particles(wall, dim: int, d0: float, across: float, along: float, layers: int):
    """Positions (n, dim) and volumes (n,) of the virtual particles of a CylinderWall."""
    thickness = layers * across
    if wall.fluid == "inside":
        r, th, area = annulus_rings(wall.radius + thickness, wall.radius, across, along)
    else:
        inner = max(0.0, wall.radius - thickness)
        r, th, area = annulus_rings(wall.radius, inner, across, along)
    centre = np.asarray(wall.centre, dtype=float)
    if dim == 2:
        pos = centre + np.stack([r * np.cos(th), r * np.sin(th)], axis=1)
        return pos, area
    e, u, v = axis_frame(wall.axis if wall.axis is not None else [0.0, 0.0, 1.0])
    closed = [end for end in ("base", "top") if end not in wall.open] if wall.fluid == "inside" else []
    z_lo = -thickness if "base" in closed else 0.0
    z_hi = wall.height + (thickness if "top" in closed else 0.0)
    z = _lattice_1d(z_lo, z_hi, d0)
    ring = r[None, :, None] * (np.cos(th)[None, :, None] * u + np.sin(th)[None, :, None] * v)
    shell = (centre + z[:, None, None] * e + ring).reshape(-1, 3)
    volumes = [np.tile(area, len(z)) * d0]
    blocks = [shell]
    if closed:
        # end walls: discs of the container's radius, `layers` deep beyond each closed end; the rim
        # beyond the radius belongs to the lateral shell, extended above
        rc, thc, ac = annulus_rings(wall.radius, 0.0, d0, d0)
        disc = rc[:, None] * (np.cos(thc)[:, None] * u + np.sin(thc)[:, None] * v)
        depth = (np.arange(layers) + 0.5) * across
        for end in closed:
            levels = -depth if end == "base" else wall.height + depth
            blocks.append((centre + levels[:, None, None] * e + disc[None]).reshape(-1, 3))
            volumes.append(np.tile(ac, layers) * across)
    return np.concatenate(blocks), np.concatenate(volumes)


def axial_radial(points: np.ndarray, wall, dim: int, lower, upper, periodic):
    """Axial coordinate (3D; zeros in 2D) and distance from the axis of points, nearest periodic image."""
    centre = np.asarray(wall.centre, dtype=float)
    rel = points - centre
    for a in range(dim):
        if periodic[a]:
            length = upper[a] - lower[a]
            rel[:, a] -= length * np.round(rel[:, a] / length)
    if dim == 2:
        return np.zeros(len(points)), np.sqrt((rel**2).sum(axis=1))
    e, _, _ = axis_frame(wall.axis if wall.axis is not None else [0.0, 0.0, 1.0])
    z = rel @ e
    radial = rel - z[:, None] * e
    return z, np.sqrt((radial**2).sum(axis=1))


def clear_of_cylinder(points: np.ndarray, wall, dim: int, d0: float, lower, upper, periodic) -> np.ndarray:
    """Mask of the points on the fluid side of a cylinder wall, at least d0/2 from its surface."""
    z, r = axial_radial(points, wall, dim, lower, upper, periodic)
    gap = 0.5 * d0 * (1.0 - 1e-6)
    if wall.fluid == "inside":
        keep = r <= wall.radius - gap
        if dim == 3:
            lo = gap if "base" not in wall.open else -math.inf
            hi = wall.height - gap if "top" not in wall.open else math.inf
            keep &= (z >= lo) & (z <= hi)
        return keep
    blocked = r < wall.radius + gap
    if dim == 3:
        blocked &= (z > -gap) & (z < wall.height + gap)
    return ~blocked


