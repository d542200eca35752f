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


# --- the sphere obstacle (csph.scene.walls.sphere) ---------------------------------------------------

import math  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from csph.analysis.fill import cavity_volume, lost_mask  # noqa: E402
from csph.scene.build import build_scene  # noqa: E402
from csph.scene.region import in_cavity, solid_side  # noqa: E402
from csph.scene.walls.sphere import sphere_shells  # noqa: E402
from tests.helpers import errors, loaded  # noqa: E402

CENTRE, RADIUS, D0 = [0.14, 0.04, 0.035], 0.035, 0.01
TANK = {"type": "box", "min": [0.0, 0.0, 0.0], "max": [0.2, 0.08, 0.14], "open": ["+z"]}


def sphere_case(**changes) -> dict:
    """A water column of 8 x 8 x 10 cm at rest in a 3D tank, a sphere of radius 3.5 cm on the floor
    beside it (the scheme options of tests/test_curved.py's ring at rest: no new kernel variant)."""
    data = {
        "name": "sphere_dam", "dimension": 3, "particles": {"spacing": D0, "smoothing_ratio": 1.3},
        "fluid": {"density": 1000.0, "kinematic_viscosity": 1e-3},
        "equation_of_state": {"form": "linear", "sound_speed": 15.0},
        "scheme": {"density_diffusion": {"form": "delta_sph", "coefficient": 0.1}},
        "time": {"end": 0.15}, "body_force": [0, 0, -9.81],
        "walls": [TANK, {"type": "sphere", "centre": CENTRE, "radius": RADIUS}],
        "wall_particles": {"hydrostatic_correction": True},
        "fluid_blocks": [{"min": [0.0, 0.0, 0.0], "max": [0.08, 0.08, 0.1], "hydrostatic": True}],
        "output": {"every": 0.1},
    }
    data.update(changes)
    return data


def _nearest_gaps(points: np.ndarray) -> np.ndarray:
    d2 = ((points[:, None, :] - points[None, :, :]) ** 2).sum(axis=2)
    np.fill_diagonal(d2, np.inf)
    return np.sqrt(d2.min(axis=1))


@pytest.mark.parametrize("radius", [0.035, 0.1])
def test_sphere_shells_cover_the_sphere_at_the_spacing_asked_for(radius):
    layers, band, along = 3, 0.01, 0.01
    inner = max(0.0, radius - layers * band)
    pos, volume = sphere_shells(radius, inner, band, along)
    r = np.sqrt((pos**2).sum(axis=1))
    # the volumes partition the solid shell exactly
    assert math.isclose(volume.sum(), 4 / 3 * math.pi * (radius**3 - inner**3), rel_tol=1e-12)
    shells = np.unique(np.round(r, 12))
    assert len(shells) == layers
    for k, shell in enumerate(sorted(shells, reverse=True)):
        assert math.isclose(shell, radius - (k + 0.5) * band, rel_tol=1e-9)  # band middles, d0 apart
        on = np.isclose(r, shell, rtol=1e-9)
        # count against the shell's area over along^2: at least it (no gap wider than `along`), and
        # more by at most 0.5 along / r, what rounding the ring counts up adds (measured: 0.43 along / r
        # at r = 0.01, 0.29 at 0.03, 0.20 at 0.095; 1.43, 1.10 and 1.02 times the area over along^2)
        ratio = on.sum() / (4 * math.pi * shell**2 / along**2)
        assert 1.0 <= ratio <= 1.0 + 0.5 * along / shell, (shell, ratio)
        gaps = _nearest_gaps(pos[on])
        assert gaps.max() <= along * (1 + 1e-9) and gaps.min() >= 0.5 * along


def test_the_scene_has_a_sphere_of_wall_particles_and_fluid_clear_of_it():
    case = loaded(sphere_case(fluid_blocks=[{"min": [0.0, 0.0, 0.0], "max": [0.2, 0.08, 0.1]}])).case
    scene = build_scene(case)
    layers = 3  # auto: 2h = 2.6 d0
    r = np.sqrt(((scene.position - CENTRE) ** 2).sum(axis=1))
    wall = (scene.kind == 1) & (r < RADIUS + 1e-12)
    fluid = scene.kind == 0
    assert r[wall].max() < RADIUS and r[wall].min() > RADIUS - layers * D0
    # the sphere's particles carry its three layers' volume; the box's carry their own
    assert math.isclose(scene.mass[wall].sum() / 1000.0, 4 / 3 * math.pi * (RADIUS**3 - (RADIUS - layers * D0) ** 3),
                        rel_tol=1e-12)
    assert r[fluid].min() >= RADIUS + 0.5 * D0 * (1 - 1e-6)
    # the lattice points cut are those within d0/2 of the sphere: about the volume of radius R + d0/2
    # over d0^3, 268 (the lattice holds 268 of its points)
    cut = 20 * 8 * 10 - fluid.sum()
    assert abs(cut * D0**3 / (4 / 3 * math.pi * (RADIUS + 0.5 * D0) ** 3) - 1) < 0.1
    assert any("were left out" in n for n in scene.notes)


def test_sphere_solid_side_cavity_and_volume():
    case = loaded(sphere_case()).case
    lower, upper, periodic = np.zeros(3), np.array([0.2, 0.08, 0.14]), np.zeros(3, dtype=bool)
    directions = np.array([[1.0, 0, 0], [0, 0, 1.0], [0.6, 0.0, 0.8], [-1.0, 0, 0]])
    tol = 0.5 * D0
    for depth, solid in ((0.6 * D0, True), (0.4 * D0, False), (-0.4 * D0, False)):
        points = CENTRE + (RADIUS - depth) * directions
        assert (solid_side(case, 1, points, tol, lower, upper, periodic) == solid).all(), depth
    # the cavity: the tank less the sphere
    inside_sphere = np.array([CENTRE, [0.14, 0.04, 0.05]])
    outside_sphere = np.array([[0.05, 0.04, 0.05], [0.14, 0.04, 0.09], [0.19, 0.07, 0.01]])
    assert not in_cavity(case, inside_sphere, tol, lower, upper, periodic).any()
    assert in_cavity(case, outside_sphere, tol, lower, upper, periodic).all()
    assert math.isclose(cavity_volume(case), 0.2 * 0.08 * 0.14 - 4 / 3 * math.pi * RADIUS**3, rel_tol=1e-12)


def test_sphere_in_a_periodic_channel_keeps_fluid_clear_across_the_boundary():
    data = sphere_case(domain={"min": [0.0, 0.0, 0.0], "max": [0.2, 0.08, 0.14], "periodic": [True, False, False]},
                       walls=[{**TANK, "open": ["-x", "+x", "+z"]},
                              {"type": "sphere", "centre": [0.01, 0.04, 0.05], "radius": 0.03}],
                       fluid_blocks=[{"min": [0.0, 0.0, 0.0], "max": [0.2, 0.08, 0.1]}])
    scene = build_scene(loaded(data).case)
    rel = scene.position - [0.01, 0.04, 0.05]
    rel[:, 0] -= 0.2 * np.round(rel[:, 0] / 0.2)
    r = np.sqrt((rel**2).sum(axis=1))
    assert r[scene.kind == 0].min() >= 0.03 + 0.5 * D0 * (1 - 1e-6)
    sphere = (scene.kind == 1) & (r < 0.03)
    assert (scene.position[sphere, 0] >= 0.0).all() and (scene.position[sphere, 0] < 0.2).all()
    assert (scene.position[sphere, 0] > 0.15).any()  # wrapped across x = 0


def test_sphere_case_errors():
    two_d = sphere_case(dimension=2, walls=[{"type": "sphere", "centre": [0.1, 0.05], "radius": 0.02}],
                        fluid_blocks=[{"min": [0.0, 0.0], "max": [0.05, 0.05]}], body_force=[0, -9.81])
    assert any("walls.0.type: a sphere is 3D" in e for e in errors(two_d))
    short = sphere_case(walls=[TANK, {"type": "sphere", "centre": [0.1, 0.05], "radius": 0.02}])
    assert any("walls.1.centre: has 2 entries but the case is 3D" in e for e in errors(short))
    assert any("radius" in e for e in errors(sphere_case(walls=[{"type": "sphere", "centre": CENTRE, "radius": 0}])))


def test_a_dam_break_onto_a_sphere_keeps_the_fluid_out_of_it():
    """The column collapses and runs into the sphere in 0.12 s (580 steps of 640 fluid and 4,149 wall
    particles): no fluid particle gets more than d0/2 into it (lost_particles), and the front has reached
    it (measured: closest 0.0385 m from the centre, R + 0.35 d0). Without the sphere's wall particles 2
    and 16 fluid particles are inside it at 0.09 and 0.12 s, and this test fails."""
    from csph.engine.simulation import Simulation

    case = loaded(sphere_case(time={"end": 0.12})).case
    sim = Simulation(case)
    closest = []
    for t in (0.06, 0.09, 0.12):
        sim.advance_to(t)
        s = sim.state
        lost = lost_mask(case, s.position, s.kind, sim.scene.lower, sim.scene.upper, sim.scene.periodic)
        assert int(lost.sum()) + sim.system.neighbours.outside == 0, t
        fluid = s.kind == 0
        closest.append(np.sqrt(((s.position[fluid] - CENTRE) ** 2).sum(axis=1)).min())
    assert min(closest) > RADIUS - 0.5 * D0
    assert closest[-1] < RADIUS + 1.5 * D0  # the fluid is against the sphere
