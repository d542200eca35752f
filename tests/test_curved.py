"""Curved geometry: ring lattices, cylinder walls, the fluid clearance, and their case-file errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from csph.case.checks import has_free_surface
from csph.errors import CaseError
from csph.scene.build import build_scene
from csph.scene.curved import annulus_rings, cylinder_wall_particles
from tests.helpers import errors, loaded


def spin_case(**changes) -> dict:
    data = {
        "name": "spin",
        "dimension": 2,
        "particles": {"spacing": 0.05},
        "fluid": {"density": 1000.0, "kinematic_viscosity": 0.1},
        "equation_of_state": {"form": "linear", "sound_speed": 20.0},
        "time": {"end": 0.1},
        "walls": [{"type": "cylinder", "centre": [0.0, 0.0], "radius": 1.0, "fluid": "inside"}],
        "fluid_blocks": [{"type": "cylinder", "min": [-1.0, -1.0], "max": [1.0, 1.0], "lattice": "rings",
                          "velocity": {"type": "rotation", "angular_velocity": 2.0, "centre": [0.0, 0.0]}}],
        "output": {"every": 0.1},
    }
    data.update(changes)
    return data


@pytest.mark.parametrize("outer,inner,band", [(1.0, 0.0, 0.05), (1.0, 0.3, 0.05), (0.37, 0.0, 0.05), (2.0, 1.9, 0.03)])
def test_rings_partition_the_annulus_area(outer, inner, band):
    r, theta, area = annulus_rings(outer, inner, band, band)
    assert math.isclose(area.sum(), math.pi * (outer**2 - inner**2), rel_tol=1e-12)
    assert r.min() >= inner and r.max() < outer
    # each particle's area is close to band^2: the lattice keeps the fluid's number density
    assert np.all(np.abs(area / band**2 - 1.0) < 0.25)
    # no gap along a ring is wider than the spacing asked for
    for radius in np.unique(r[r > 0]):
        count = np.count_nonzero(r == radius)
        assert 2 * math.pi * radius / count <= band * (1 + 1e-9) or count == max(1, round(2 * math.pi * radius / band))


def test_cylinder_walls_fill_their_shell():
    scene = build_scene(loaded(spin_case()).case)
    wall = scene.kind == 1
    r = np.sqrt((scene.position[wall] ** 2).sum(axis=1))
    layers = 3  # auto: 2h = 2.6 d0 of support beyond the first fluid ring
    assert r.min() > 1.0 and r.max() < 1.0 + layers * 0.05
    assert math.isclose(scene.mass[wall].sum() / 1000.0, math.pi * ((1.0 + layers * 0.05) ** 2 - 1.0), rel_tol=1e-12)
    fluid = scene.kind == 0
    rf = np.sqrt((scene.position[fluid] ** 2).sum(axis=1))
    # the outermost ring sits d0/2 inside the wall; the masses add up to the disc's
    assert math.isclose(rf.max(), 1.0 - 0.025, rel_tol=1e-12)
    assert math.isclose(scene.mass[fluid].sum() / 1000.0, math.pi, rel_tol=1e-12)
    # rigid rotation at 2 rad/s, with the centrifugal pressure rho Omega^2 r^2 / 2 in the density
    u = scene.velocity[fluid]
    assert np.allclose(u[:, 0], -2.0 * scene.position[fluid, 1]) and np.allclose(u[:, 1], 2.0 * scene.position[fluid, 0])
    p = (scene.density[fluid] - 1000.0) * 20.0**2
    assert np.allclose(p, 0.5 * 1000.0 * 4.0 * rf**2, rtol=1e-9)
    assert not has_free_surface(loaded(spin_case()).case)


def test_square_lattice_is_cut_d0_half_from_curved_walls():
    data = spin_case()
    data["fluid_blocks"][0]["lattice"] = "cartesian"
    scene = build_scene(loaded(data).case)
    rf = np.sqrt((scene.position[scene.kind == 0] ** 2).sum(axis=1))
    assert rf.max() <= 1.0 - 0.025 + 1e-12
    assert any("were left out" in n for n in scene.notes)


def test_obstacle_in_a_periodic_cell_keeps_fluid_clear_across_the_boundary():
    data = spin_case(
        domain={"min": [0.0, 0.0], "max": [1.0, 1.0], "periodic": [True, True]},
        walls=[{"type": "cylinder", "centre": [0.0, 0.5], "radius": 0.2, "fluid": "outside"}],
        fluid_blocks=[{"min": [0.0, 0.0], "max": [1.0, 1.0]}],
    )
    scene = build_scene(loaded(data).case)
    wall, fluid = scene.kind == 1, scene.kind == 0
    assert np.all((scene.position[wall] >= 0.0) & (scene.position[wall] < 1.0))
    rel = scene.position[fluid] - [0.0, 0.5]
    rel[:, 0] -= np.round(rel[:, 0])
    assert np.sqrt((rel**2).sum(axis=1)).min() >= 0.2 + 0.025 * (1 - 1e-6)
    rel_w = scene.position[wall] - [0.0, 0.5]
    rel_w[:, 0] -= np.round(rel_w[:, 0])
    assert np.sqrt((rel_w**2).sum(axis=1)).max() < 0.2


def test_3d_cup_has_end_walls_and_a_shell_of_the_right_volume():
    cup = {"type": "cylinder", "centre": [0.0, 0.0, 0.0], "radius": 0.5, "fluid": "inside", "axis": [1.0, 1.0, 0.0],
           "height": 0.6, "open": ["top"]}
    case = loaded(spin_case(dimension=3, walls=[cup], fluid_blocks=[{"min": [-0.2] * 3, "max": [0.2] * 3}])).case
    d0, layers = 0.05, 3
    pos, vol = cylinder_wall_particles(case.walls[0], 3, d0, d0, d0, layers)
    t = layers * d0
    shell = math.pi * ((0.5 + t) ** 2 - 0.5**2) * (0.6 + t)  # extended below the closed base
    base = math.pi * 0.5**2 * t
    assert math.isclose(vol.sum(), shell + base, rel_tol=1e-9)
    e = np.array([1.0, 1.0, 0.0]) / math.sqrt(2)
    z = pos @ e
    assert z.min() > -t and z.max() < 0.6
    assert has_free_surface(case)  # open top


def test_curved_geometry_errors():
    assert any("walls.0.height" in m and "2D cylinder" in m for m in errors(spin_case(walls=[
        {"type": "cylinder", "centre": [0.0, 0.0], "radius": 1.0, "fluid": "inside", "height": 1.0}])))
    three_d = spin_case(dimension=3, fluid_blocks=[{"min": [-0.2] * 3, "max": [0.2] * 3}],
                        walls=[{"type": "cylinder", "centre": [0.0, 0.0, 0.0], "radius": 1.0, "fluid": "inside"}])
    assert any("needs its length" in m and "walls.0.height" in m for m in errors(three_d))
    oval = spin_case()
    oval["fluid_blocks"][0]["max"] = [1.0, 0.8]
    assert any("square cross-section" in m for m in errors(oval))
    rings_box = spin_case()
    rings_box["fluid_blocks"][0]["type"] = "box"
    assert any("ring lattice needs type: cylinder" in m for m in errors(rings_box))
    spin_vector = spin_case()
    spin_vector["fluid_blocks"][0]["velocity"]["angular_velocity"] = [0.0, 1.0]
    assert any("angular velocity is one number" in m for m in errors(spin_vector))


def test_a_block_entirely_inside_an_obstacle_is_refused():
    data = spin_case(walls=[{"type": "cylinder", "centre": [0.0, 0.0], "radius": 2.0, "fluid": "outside"}])
    with pytest.raises(CaseError) as info:
        build_scene(loaded(data).case)
    assert "fluid_blocks.0" in str(info.value) and "walls.0" in str(info.value)


def ring_at_rest(spacing, times):
    """A 3D annulus of water at rest with its hydrostatic pressure in a ring cup (outer wall 0.1 m, core
    0.04 m), 6 cm deep; returns (max speed, max pressure error / rho g H, lost particles) at each time."""
    from csph.analysis.fill import lost_mask
    from csph.engine.simulation import Simulation

    data = {
        "name": "ring_rest", "dimension": 3, "particles": {"spacing": spacing, "smoothing_ratio": 1.3},
        "fluid": {"density": 1000.0, "kinematic_viscosity": 1e-3},
        "equation_of_state": {"form": "linear", "sound_speed": 15.0},
        "scheme": {"density_diffusion": {"form": "delta_sph", "coefficient": 0.1}},
        "time": {"end": max(times)}, "body_force": [0, 0, -9.81],
        "walls": [{"type": "cylinder", "centre": [0, 0, 0], "radius": 0.1, "fluid": "inside", "height": 0.1,
                   "open": ["top"]},
                  {"type": "cylinder", "centre": [0, 0, 0], "radius": 0.04, "fluid": "outside", "height": 0.1}],
        "wall_particles": {"hydrostatic_correction": True},
        "fluid_blocks": [{"type": "cylinder", "min": [-0.1, -0.1, 0], "max": [0.1, 0.1, 0.06], "axis": "z",
                          "inner_radius": 0.04, "lattice": "rings", "hydrostatic": True}],
        "output": {"every": 0.1},
    }
    case = loaded(data).case
    sim = Simulation(case)
    out = []
    for t in times:
        sim.advance_to(t)
        s = sim.state
        fluid = s.kind == 0
        p_exact = 1000 * 9.81 * (0.06 - s.position[fluid, 2])
        lost = lost_mask(case, s.position, s.kind, sim.scene.lower, sim.scene.upper, sim.scene.periodic)
        out.append((np.abs(s.velocity[fluid]).max(), np.abs(s.pressure[fluid] - p_exact).max() / (1000 * 9.81 * 0.06),
                    int(lost.sum()) + sim.system.neighbours.outside))
    return out


def test_curved_walls_hold_a_ring_of_fluid_at_rest_coarse():
    # measured at d0 = 12.5 mm (5 rings, 5 layers): max speed 0.076, 0.042, 0.030 m/s at 0.1, 0.2, 0.3 s
    (u1, _, lost1), (u3, _, lost3) = ring_at_rest(0.0125, (0.1, 0.3))
    assert lost1 == 0 and lost3 == 0
    assert u3 < u1 < 0.1 * np.sqrt(9.81 * 0.06)


@pytest.mark.slow
def test_curved_walls_hold_a_ring_of_fluid_at_rest():
    # measured at d0 = 7.5 mm (8 rings, 8 layers, 3,784 fluid): max speed 4.3e-3 m/s, pressure within 4.2 %
    for speed, pressure_error, lost in ring_at_rest(0.0075, (0.2, 0.5)):
        assert lost == 0 and speed < 0.01 * np.sqrt(9.81 * 0.06) and pressure_error < 0.05
