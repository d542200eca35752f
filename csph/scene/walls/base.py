"""The contract every wall type keeps: `WallGeometry`, one subclass per `walls` entry type.

A wall type is its schema entry (csph.case.schema, the fields and the checks that need only the case)
and one module here with its geometry: a WallGeometry subclass, whose `type` is the schema's `type`
value, exported as the module's `GEOMETRY`. The scene builder (csph.scene.build), the cavity and
solid-side tests (csph.scene.region) and the fill measures (csph.analysis.fill) ask each wall through
this interface and never test its class (docs/adding-a-wall.md).

Tolerances follow csph.scene.region: a point is on the solid side only if it is more than `tol` into it,
and enclosed if it is within `tol` of the cavity; a negative `tol` asks for points at least |tol| clear.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Region", "WallGeometry"]


@dataclass(frozen=True)
class Region:
    """The simulation region as the walls see it: its corners [m] and its periodic axes (the domain's
    box, or the bounding box of walls and fluid when there is no domain)."""

    lower: np.ndarray
    upper: np.ndarray
    periodic: np.ndarray

    def nearest(self, rel: np.ndarray) -> np.ndarray:
        """Offsets `rel` (n, dim), in place, to their nearest periodic image."""
        for a in range(len(self.periodic)):
            if self.periodic[a]:
                length = self.upper[a] - self.lower[a]
                rel[:, a] -= length * np.round(rel[:, a] / length)
        return rel

    def wrap(self, points: np.ndarray) -> np.ndarray:
        """Points (n, dim), in place, into the region along its periodic axes."""
        for a in range(len(self.periodic)):
            if self.periodic[a]:
                length = self.upper[a] - self.lower[a]
                points[:, a] = self.lower[a] + np.mod(points[:, a] - self.lower[a], length)
        return points


class WallGeometry:
    """One wall of a case: `spec` is its validated schema entry, `index` its place in case.walls.

    Class attributes a subclass sets:
      type: the schema's `type` value it serves.
      cuts_fluid: fluid lattice points are kept only where `clear` says (curved walls, STL, blocks);
        walls without it (boxes, planes) are met by the checks on the fluid blocks' corners instead.
      overlap_is_error: a fluid lattice point that `clear` refuses is an error (`overlap_error`), not
        a point silently left out (block walls: the solid is meant to be where no fluid was given).
      enclosing_rank: the rank of the wall when it encloses the fluid (`cavity_rank`).
    """

    type: str = ""
    cuts_fluid: bool = False
    overlap_is_error: bool = False
    enclosing_rank: int | None = None

    @classmethod
    def cavity_rank(cls, spec) -> int | None:
        """None, or the wall entry `spec` encloses the fluid: among the walls that do, those of the lowest
        rank are the cavity (STL moulds 0, boxes 1, round containers 2; csph.scene.region). A class
        method, so that the cavity is found without reading STL files."""
        return cls.enclosing_rank

    def __init__(self, case, index: int, surface=None):
        """`surface`: the checked STL surface of an STL wall (csph.scene.stl.Surface), read when not given."""
        self.case = case
        self.index = index
        self.spec = case.walls[index]
        self.dim = case.dimension
        self.d0 = case.particles.spacing

    # -- extent -----------------------------------------------------------------------------------
    def bounds(self) -> tuple:
        """(lower, upper) the wall adds to the bounding box of the scene when there is no domain [m]."""
        raise NotImplementedError

    def holds(self) -> tuple | None:
        """(lower, upper) of the space the wall holds fluid in [m], or None when it bounds nothing
        (obstacles, planes, blocks): the union of these bounds where an inlet's jet can reach."""
        return None

    def clip(self, lower: np.ndarray, upper: np.ndarray) -> None:
        """Cut the reach (lower, upper), in place, by a bound the wall sets on every point (a plane)."""

    # -- particles --------------------------------------------------------------------------------
    def particles(self, layers: int, region: Region) -> tuple:
        """(positions (n, dim), volume: a number or (n,)) of the wall's virtual particles, `layers` deep;
        `region`: the simulation region (planes span it; periodic walls are wrapped into it)."""
        raise NotImplementedError

    def reflect(self, points: np.ndarray, region: Region) -> np.ndarray | None:
        """The points mirrored across every part of the wall's surface whose solid side holds them, along
        its normal (through an edge or a corner of the surface, so, a point reflection there): the mirror
        points of wall_particles.treatment: mirror (csph.scene.mirror). None where the type does not serve
        mirror walls."""
        return None

    @property
    def motion(self):
        """The wall's prescribed motion (csph.case.schema.WallMotion), or None when it stays."""
        return None

    # -- sides ------------------------------------------------------------------------------------
    def clear(self, points: np.ndarray, region: Region) -> np.ndarray:
        """Mask of the fluid lattice points the wall lets the fluid start at (cuts_fluid walls): on its
        fluid side and at least d0/2 from its surface."""
        return np.ones(len(points), dtype=bool)

    def overlap_error(self, block_index: int, count: int, lattice: int) -> str:
        """The error for fluid block `block_index`, `count` of whose `lattice` points `clear` refused
        (overlap_is_error walls)."""
        raise NotImplementedError

    def solid_side(self, points: np.ndarray, tol: float, region: Region, time: float = 0.0) -> np.ndarray:
        """Mask of the points more than `tol` on the wall's solid side at `time`."""
        raise NotImplementedError

    # -- the cavity -------------------------------------------------------------------------------
    def encloses(self, points: np.ndarray, tol: float, region: Region, solid: np.ndarray | None = None) -> np.ndarray:
        """Mask of the points inside the wall's cavity or within `tol` of it (enclosing walls);
        `solid`: solid_side at this `tol`, where the caller has it."""
        raise NotImplementedError

    def cavity_volume(self) -> float:
        """Volume of the cavity the wall encloses [m^3; 2D m^2] (enclosing walls)."""
        raise NotImplementedError

    def solid_volume(self) -> float:
        """Volume the wall takes out of the cavity it stands in [m^3; 2D m^2]: an obstacle's; 0 for the
        rest (a block wall may move out of the cavity, and is not counted)."""
        return 0.0

    # -- messages ---------------------------------------------------------------------------------
    @classmethod
    def summary(cls, spec, dim: int) -> str:
        """'box [0, 0] to [0.05, 0.07], open +y': the wall entry `spec` as messages name it, without its
        index (a class method: naming a wall reads no file)."""
        raise NotImplementedError

    def describe(self) -> str:
        """'walls.0 (box [0, 0] to [0.05, 0.07], open +y)'."""
        return f"walls.{self.index} ({self.summary(self.spec, self.dim)})"


def fmt(values) -> str:
    """[0, 0.05]: a vector as messages write it."""
    return "[" + ", ".join(f"{x:.6g}" for x in values) + "]"


def lattice_1d(lo: float, hi: float, step: float) -> np.ndarray:
    """Points (i + 1/2) step from lo, as many as fit in [lo, hi] to the nearest whole number (at least 1)."""
    n = max(1, int(round((hi - lo) / step)))
    return lo + (np.arange(n) + 0.5) * step


def grid(axes_points: list) -> np.ndarray:
    """The points (n, dim) of the product of the axes' points, the last axis fastest."""
    mesh = np.meshgrid(*axes_points, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)
