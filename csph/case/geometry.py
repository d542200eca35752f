"""Geometry of case sections that the checks and the scene builder share (numpy only)."""

from __future__ import annotations

import numpy as np

__all__ = ["axis_frame", "cylinder_bounds"]


def axis_frame(axis) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(e, u, v): unit axis e and two unit vectors u, v spanning the plane normal to it (right-handed)."""
    e = np.asarray(axis, dtype=float)
    e = e / np.linalg.norm(e)
    helper = np.eye(3)[int(np.argmin(np.abs(e)))]
    u = np.cross(e, helper)
    u /= np.linalg.norm(u)
    v = np.cross(e, u)
    return e, u, v


def cylinder_bounds(wall, dim: int) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box (lower, upper) of a cylinder wall's surface [m]."""
    centre = np.asarray(wall.centre, dtype=float)
    if dim == 2 or len(centre) == 2:
        return centre - wall.radius, centre + wall.radius
    e, _, _ = axis_frame(wall.axis if wall.axis is not None else [0.0, 0.0, 1.0])
    top = centre + (wall.height or 0.0) * e
    reach = wall.radius * np.sqrt(np.clip(1.0 - e * e, 0.0, 1.0))
    return np.minimum(centre, top) - reach, np.maximum(centre, top) + reach
