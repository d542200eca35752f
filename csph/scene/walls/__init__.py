"""The geometry of each wall type, one module per `walls` entry type of the case file.

Each module holds a csph.scene.walls.base.WallGeometry subclass and exports it as `GEOMETRY`; the
registry `GEOMETRIES` maps the schema's `type` value to it, found by importing every module of this
package, so a new wall type is its schema entry and one module here (docs/adding-a-wall.md).
"""

from __future__ import annotations

import importlib
import pkgutil

from csph.scene.walls.base import Region, WallGeometry

__all__ = ["GEOMETRIES", "Region", "WallGeometry", "wall_geometry", "wall_geometries"]


def _registry() -> dict:
    found = {}
    for module in sorted(m.name for m in pkgutil.iter_modules(__path__)):
        if module == "base":
            continue
        geometry = importlib.import_module(f"{__name__}.{module}").GEOMETRY
        found[geometry.type] = geometry
    return found


GEOMETRIES: dict[str, type[WallGeometry]] = _registry()


def wall_geometry(case, index: int, surfaces: dict | None = None) -> WallGeometry:
    """The geometry of case.walls[index]; `surfaces`: the STL walls' checked surfaces by wall index
    (csph.scene.stl.stl_surfaces), read when not given."""
    spec = case.walls[index]
    surface = surfaces.get(index) if surfaces is not None else None
    return GEOMETRIES[spec.type](case, index, surface)


def wall_geometries(case, surfaces: dict | None = None) -> list[WallGeometry]:
    """The geometry of every wall, in the order of case.walls."""
    return [wall_geometry(case, i, surfaces) for i in range(len(case.walls))]
