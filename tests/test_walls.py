"""The wall contract: every wall type of the schema has its geometry (csph.scene.walls)."""

from __future__ import annotations

import typing

from csph.case.schema import Wall, WallEntry
from csph.scene.walls import GEOMETRIES, WallGeometry


def test_every_wall_type_has_one_geometry():
    entries = typing.get_args(typing.get_args(Wall)[0])
    types = {typing.get_args(e.model_fields["type"].annotation)[0]: e for e in entries}
    assert set(types) == set(GEOMETRIES)
    for name, entry in types.items():
        assert issubclass(entry, WallEntry) and issubclass(GEOMETRIES[name], WallGeometry)
        assert GEOMETRIES[name].type == name
