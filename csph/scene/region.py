"""Where the walls let the fluid be: the solid side of each wall, and the cavity the walls enclose.

One description of each wall type's sides, used wherever csph asks it: the scene builder (an inlet must
open into the cavity) and the fill measures (lost particles, and the fill fraction, which counts only the
fluid inside the cavity). Each wall type's tests are its geometry's (csph.scene.walls, one module per
type); this module combines them over the walls of a case.

- The solid side of a wall (`solid_side`): beyond a closed face of a box (within the face's span), behind
  a plane, inside an obstacle (a cylinder, sphere or STL surface with the fluid outside) or a block wall
  (where it is at the time), outside a round container (within its span, or beyond a closed end) or an
  STL mould. Open faces bound nothing.
- The cavity (`cavity_walls`, `enclosed`): the inside of the walls that hold the fluid in, those of the
  lowest cavity rank (WallGeometry.cavity_rank): the STL moulds if there are any, else the boxes (each
  with its open faces as bounds: fluid above an open top is not in the box), else the round containers,
  else the domain; None when nothing encloses the fluid. `in_cavity` is the cavity less the solid side
  of every wall (obstacles, blocks, planes).

Every mask takes a tolerance `tol` [m]: a point counts as on the solid side only if it is more than
`tol` into it (so `tol` = d0/2 spares the fluid an impact presses into the first wall layer), and as
enclosed if it is within `tol` of the cavity; a negative `tol` asks for points at least |tol| clear of
the walls instead. An STL surface takes the tolerance by probing +-|tol| along each axis.
"""

from __future__ import annotations

import numpy as np

from csph.case.schema import Case
from csph.scene.walls import GEOMETRIES, Region, wall_geometries, wall_geometry

__all__ = ["solid_side", "solid_sides", "behind_walls", "cavity_walls", "enclosed", "in_cavity", "describe_wall",
           "describe_cavity"]


def solid_side(case: Case, index: int, points: np.ndarray, tol: float, lower, upper, periodic,
               surfaces: dict | None = None, time: float = 0.0) -> np.ndarray:
    """Mask of the points more than `tol` on the solid side of wall `index` (module docstring);
    `lower`, `upper`, `periodic`: the simulation region, for the nearest periodic image; `surfaces`:
    the STL walls' surfaces by wall index (csph.scene.stl.stl_surfaces); `time`: where a moving block is."""
    return wall_geometry(case, index, surfaces).solid_side(points, tol, Region(lower, upper, periodic), time)


def solid_sides(case: Case, points: np.ndarray, tol: float, lower, upper, periodic, surfaces: dict | None = None,
                time: float = 0.0) -> list[np.ndarray]:
    """solid_side of every wall, in the order of case.walls."""
    region = Region(lower, upper, periodic)
    return [g.solid_side(points, tol, region, time) for g in wall_geometries(case, surfaces)]


def behind_walls(case: Case, points: np.ndarray, tol: float, lower, upper, periodic, surfaces: dict | None = None,
                 time: float = 0.0, sides: list | None = None) -> np.ndarray:
    """Mask of the points more than `tol` on the solid side of some wall; `sides`: solid_sides at this
    `tol`, where the caller has them."""
    if sides is None:
        sides = solid_sides(case, points, tol, lower, upper, periodic, surfaces, time)
    return np.logical_or.reduce(sides) if sides else np.zeros(len(points), dtype=bool)


def cavity_walls(case: Case) -> tuple[str, list[int]] | None:
    """(kind, wall indices) of what encloses the fluid: the walls of the lowest cavity rank, named by
    their type (('stl', moulds), ('box', boxes), ('cylinder', round containers)), or ('domain', []);
    None when nothing does."""
    ranks = [GEOMETRIES[w.type].cavity_rank(w) for w in case.walls]
    present = [r for r in ranks if r is not None]
    if present:
        lowest = min(present)
        found = [i for i, r in enumerate(ranks) if r == lowest]
        return case.walls[found[0]].type, found
    if case.domain is not None:
        return "domain", []
    return None


def enclosed(case: Case, points: np.ndarray, tol: float, lower, upper, periodic,
             surfaces: dict | None = None, sides: list | None = None) -> np.ndarray:
    """Mask of the points inside the cavity's enclosing walls (cavity_walls), or within `tol` of them;
    every point when nothing encloses the fluid. `sides`: solid_sides at this `tol`, where the caller has
    them: an STL mould's enclosed points are then the complement of its solid side, not tested again."""
    dim = case.dimension
    x = points
    found = cavity_walls(case)
    if found is None:
        return np.ones(len(x), dtype=bool)
    kind, indices = found
    if kind == "domain":
        inside = np.ones(len(x), dtype=bool)
        for a in range(dim):
            if not (case.domain.periodic and case.domain.periodic[a]):
                inside &= (x[:, a] >= case.domain.min[a] - tol) & (x[:, a] <= case.domain.max[a] + tol)
        return inside
    region = Region(lower, upper, periodic)
    out = np.zeros(len(x), dtype=bool)
    for i in indices:
        out |= wall_geometry(case, i, surfaces).encloses(x, tol, region, sides[i] if sides is not None else None)
    return out


def in_cavity(case: Case, points: np.ndarray, tol: float, lower, upper, periodic, surfaces: dict | None = None,
              time: float = 0.0) -> np.ndarray:
    """Mask of the points in the cavity: enclosed (within `tol`) and not more than `tol` on the solid
    side of any wall."""
    sides = solid_sides(case, points, tol, lower, upper, periodic, surfaces, time)
    return (enclosed(case, points, tol, lower, upper, periodic, surfaces, sides)
            & ~behind_walls(case, points, tol, lower, upper, periodic, surfaces, time, sides))


def describe_wall(case: Case, index: int) -> str:
    """'walls.0 (box [0, 0] to [0.05, 0.07], open +y)': a wall as messages name it."""
    spec = case.walls[index]
    return f"walls.{index} ({GEOMETRIES[spec.type].summary(spec, case.dimension)})"


def describe_cavity(case: Case) -> str:
    """The cavity's enclosing walls as messages name them, e.g. 'the box walls.0 ([0, 0] to [1, 1])'."""
    found = cavity_walls(case)
    if found is None:
        return "the walls"
    kind, indices = found
    if kind == "domain":
        v = case.domain
        return "the domain [" + ", ".join(f"{x:.6g}" for x in v.min) + "] to [" + ", ".join(
            f"{x:.6g}" for x in v.max) + "]"
    return " or ".join(describe_wall(case, i) for i in indices)
