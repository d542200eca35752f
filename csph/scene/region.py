"""Where the walls let the fluid be: the solid side of each wall, and the cavity the walls enclose.

One description of each wall type's sides, used wherever csph asks it: the scene builder (an inlet must
open into the cavity) and the fill measures (lost particles, and the fill fraction, which counts only the
fluid inside the cavity).

- The solid side of a wall (`solid_side`): beyond a closed face of a box (within the face's span), behind
  a plane, inside an obstacle (a cylinder or STL surface with the fluid outside) or a block wall (where
  it is at the time), outside a round container (within its span, or beyond a closed end) or an STL
  mould. Open faces bound nothing.
- The cavity (`cavity_walls`, `enclosed`): the inside of the walls that hold the fluid in: the STL moulds
  if there are any, else the boxes (each with its open faces as bounds: fluid above an open top is not
  in the box), else the round containers, else the domain; None when nothing encloses the fluid.
  `in_cavity` is the cavity less the solid side of every wall (obstacles, blocks, planes).

Every mask takes a tolerance `tol` [m]: a point counts as on the solid side only if it is more than
`tol` into it (so `tol` = d0/2 spares the fluid an impact presses into the first wall layer), and as
enclosed if it is within `tol` of the cavity; a negative `tol` asks for points at least |tol| clear of
the walls instead. An STL surface takes the tolerance by probing +-|tol| along each axis.
"""

from __future__ import annotations

import numpy as np

from csph.case.derived import motion_displacement
from csph.case.schema import BlockWall, BoxWall, Case, CylinderWall, PlaneWall, StlWall
from csph.scene.curved import axial_radial
from csph.scene.stl import stl_fluid_side

AXES = "xyz"

__all__ = ["solid_side", "solid_sides", "behind_walls", "cavity_walls", "enclosed", "in_cavity", "describe_wall",
           "describe_cavity"]


def _stl_side(points: np.ndarray, surface, fluid: str, tol: float, want_solid: bool) -> np.ndarray:
    """Points on the solid side of an STL surface by more than `tol` (want_solid), or on its fluid side
    within `tol` of it (not want_solid), probing +-|tol| along each axis."""
    dim = points.shape[1]
    fluid_side = stl_fluid_side(points, surface, fluid)
    if tol != 0 and len(points):
        # tol > 0: a solid point is on the fluid side after all if a probe is; tol < 0: a fluid point is
        # not if a probe is solid. Only those undecided points are probed.
        undecided = np.flatnonzero(~fluid_side if tol > 0 else fluid_side)
        if len(undecided):
            offsets = abs(tol) * np.concatenate([np.eye(dim), -np.eye(dim)])
            probes = (points[undecided, None, :] + offsets[None, :, :]).reshape(-1, dim)
            probed = stl_fluid_side(probes, surface, fluid).reshape(len(undecided), 2 * dim)
            fluid_side[undecided] = probed.any(axis=1) if tol > 0 else probed.all(axis=1)
    return ~fluid_side if want_solid else fluid_side


def solid_side(case: Case, index: int, points: np.ndarray, tol: float, lower, upper, periodic,
               surfaces: dict | None = None, time: float = 0.0) -> np.ndarray:
    """Mask of the points more than `tol` on the solid side of wall `index` (module docstring);
    `lower`, `upper`, `periodic`: the simulation region, for the nearest periodic image; `surfaces`:
    the STL walls' surfaces by wall index (csph.scene.stl.stl_surfaces); `time`: where a moving block is."""
    dim = case.dimension
    w = case.walls[index]
    x = points
    if isinstance(w, BoxWall):
        out = np.zeros(len(x), dtype=bool)
        for a in range(dim):
            inside_span = np.ones(len(x), dtype=bool)
            for b in range(dim):
                if b != a:
                    inside_span &= (x[:, b] >= w.min[b]) & (x[:, b] <= w.max[b])
            if f"-{AXES[a]}" not in w.open:
                out |= inside_span & (x[:, a] < w.min[a] - tol)
            if f"+{AXES[a]}" not in w.open:
                out |= inside_span & (x[:, a] > w.max[a] + tol)
        return out
    if isinstance(w, PlaneWall):
        a = int(np.argmax(np.abs(w.normal)))
        return np.sign(w.normal[a]) * (x[:, a] - w.point[a]) < -tol
    if isinstance(w, BlockWall):
        shift = motion_displacement(w.motion, 0.0, time) if w.motion is not None else np.zeros(dim)
        inside = np.ones(len(x), dtype=bool)
        for a in range(dim):
            lo, hi = w.min[a] + shift[a], w.max[a] + shift[a]
            if periodic[a]:
                length = upper[a] - lower[a]
                rel = np.mod(x[:, a] - (lo + tol), length)
                inside &= rel < (hi - lo) - 2 * tol
            else:
                inside &= (x[:, a] > lo + tol) & (x[:, a] < hi - tol)
        return inside
    if isinstance(w, StlWall):
        return _stl_side(x, surfaces[index], w.fluid, tol, want_solid=True)
    z, r = axial_radial(x, w, dim, lower, upper, periodic)
    if w.fluid == "outside":
        span = np.ones(len(x), dtype=bool) if dim == 2 else (z > tol) & (z < w.height - tol)
        return span & (r < w.radius - tol)
    # outside a container only within its span (fluid may sit above an open cup)
    span = np.ones(len(x), dtype=bool) if dim == 2 else (z >= 0.0) & (z <= w.height)
    out = span & (r > w.radius + tol)
    if dim == 3:
        beyond_ends = ((z < -tol) & ("base" not in w.open)) | ((z > w.height + tol) & ("top" not in w.open))
        out |= (r <= w.radius) & beyond_ends
    return out


def solid_sides(case: Case, points: np.ndarray, tol: float, lower, upper, periodic, surfaces: dict | None = None,
                time: float = 0.0) -> list[np.ndarray]:
    """solid_side of every wall, in the order of case.walls."""
    return [solid_side(case, i, points, tol, lower, upper, periodic, surfaces, time) for i in range(len(case.walls))]


def behind_walls(case: Case, points: np.ndarray, tol: float, lower, upper, periodic, surfaces: dict | None = None,
                 time: float = 0.0, sides: list | None = None) -> np.ndarray:
    """Mask of the points more than `tol` on the solid side of some wall; `sides`: solid_sides at this
    `tol`, where the caller has them."""
    if sides is None:
        sides = solid_sides(case, points, tol, lower, upper, periodic, surfaces, time)
    return np.logical_or.reduce(sides) if sides else np.zeros(len(points), dtype=bool)


def cavity_walls(case: Case) -> tuple[str, list[int]] | None:
    """(kind, wall indices) of what encloses the fluid: ('stl', moulds), ('box', boxes), ('cylinder',
    round containers) or ('domain', []); None when nothing does."""
    for kind, test in (("stl", lambda w: isinstance(w, StlWall) and w.fluid == "inside"),
                       ("box", lambda w: isinstance(w, BoxWall)),
                       ("cylinder", lambda w: isinstance(w, CylinderWall) and w.fluid == "inside")):
        found = [i for i, w in enumerate(case.walls) if test(w)]
        if found:
            return kind, found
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
    out = np.zeros(len(x), dtype=bool)
    for i in indices:
        w = case.walls[i]
        if kind == "stl":
            out |= ~sides[i] if sides is not None else _stl_side(x, surfaces[i], "inside", tol, want_solid=False)
        elif kind == "box":
            inside = np.ones(len(x), dtype=bool)
            for a in range(dim):
                inside &= (x[:, a] >= w.min[a] - tol) & (x[:, a] <= w.max[a] + tol)
            out |= inside
        else:
            z, r = axial_radial(x, w, dim, lower, upper, periodic)
            inside = r <= w.radius + tol
            if dim == 3:
                inside &= (z >= -tol) & (z <= w.height + tol)
            out |= inside
    return out


def in_cavity(case: Case, points: np.ndarray, tol: float, lower, upper, periodic, surfaces: dict | None = None,
              time: float = 0.0) -> np.ndarray:
    """Mask of the points in the cavity: enclosed (within `tol`) and not more than `tol` on the solid
    side of any wall."""
    sides = solid_sides(case, points, tol, lower, upper, periodic, surfaces, time)
    return (enclosed(case, points, tol, lower, upper, periodic, surfaces, sides)
            & ~behind_walls(case, points, tol, lower, upper, periodic, surfaces, time, sides))


def _v(values) -> str:
    return "[" + ", ".join(f"{x:.6g}" for x in values) + "]"


def describe_wall(case: Case, index: int) -> str:
    """'walls.0 (box [0, 0] to [0.05, 0.07], open +y)': a wall as messages name it."""
    w = case.walls[index]
    if isinstance(w, (BoxWall, BlockWall)):
        text = f"{w.type} {_v(w.min)} to {_v(w.max)}"
        if isinstance(w, BoxWall) and w.open:
            text += f", open {' '.join(w.open)}"
    elif isinstance(w, CylinderWall):
        text = f"cylinder of radius {w.radius:.6g} about {_v(w.centre)}, fluid {w.fluid}"
        if case.dimension == 3:
            text += f", height {w.height:.6g}" + (f", open {' '.join(w.open)}" if w.open else "")
    elif isinstance(w, StlWall):
        text = f"stl {w.file}, fluid {w.fluid}"
    else:
        text = f"plane through {_v(w.point)}, normal {_v(w.normal)}"
    return f"walls.{index} ({text})"


def describe_cavity(case: Case) -> str:
    """The cavity's enclosing walls as messages name them, e.g. 'the box walls.0 ([0, 0] to [1, 1])'."""
    found = cavity_walls(case)
    if found is None:
        return "the walls"
    kind, indices = found
    if kind == "domain":
        return f"the domain {_v(case.domain.min)} to {_v(case.domain.max)}"
    return " or ".join(describe_wall(case, i) for i in indices)
