"""STL moulds: reading and checking the surface, the walls built from it, the fluid cut to it."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from csph.case.loader import load_case
from csph.engine.simulation import Simulation
from csph.errors import CaseError
from csph.scene.build import build_scene
from csph.scene.stl import winding_number
from tests.helpers import CUBE_FACES, box_surface

def tank(tmp_path, wall: dict, extra_walls=(), block_max=(0.01, 0.02, 0.02)):
    data = {
        "name": "stl_tank", "dimension": 3, "particles": {"spacing": 0.002},
        "fluid": {"density": 1000.0, "kinematic_viscosity": 1e-3},
        "equation_of_state": {"form": "linear", "sound_speed": 10.0},
        "time": {"end": 0.05}, "body_force": [0, 0, -9.81],
        "walls": [wall, *extra_walls],
        "fluid_blocks": [{"min": [0, 0, 0], "max": list(block_max)}],
        "output": {"every": 0.05},
    }
    path = tmp_path / "case.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_winding_number_is_one_inside_and_zero_outside(tmp_path):
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
    points = np.array([[0.5, 0.5, 0.5], [0.01, 0.99, 0.5], [1.5, 0.5, 0.5], [-0.01, 0.5, 0.5]])
    w = winding_number(points, v, CUBE_FACES)
    np.testing.assert_allclose(w, [1, 1, 0, 0], atol=1e-9)


def test_an_stl_box_mould_acts_as_the_box_wall(tmp_path):
    """The same tank with a box wall and with that box as an STL: the walls the fluid feels are the same,
    so the runs agree to round-off, and no particle leaves the mould."""
    box_surface(str(tmp_path / "box.stl"), [0, 0, 0], [0.02, 0.02, 0.03])
    stl_case = load_case(tank(tmp_path, {"type": "stl", "file": "box.stl"})).case
    assert stl_case.walls[0].file == str((tmp_path / "box.stl").resolve())  # resolved beside the case file
    (tmp_path / "b").mkdir()
    box_case = load_case(tank(tmp_path / "b", {"type": "box", "min": [0, 0, 0], "max": [0.02, 0.02, 0.03]})).case
    runs = []
    for case in (stl_case, box_case):
        sim = Simulation(case)
        sim.advance_to(0.05)
        s = sim.state
        fluid = s.kind == 0
        order = np.argsort(s.id[fluid])
        runs.append((s.position[fluid][order], sim))
    np.testing.assert_allclose(runs[0][0], runs[1][0], atol=1e-12)
    from csph.analysis.fill import FillMeasures

    sim = runs[0][1]
    row = FillMeasures(stl_case, sim.scene).measure(sim.state, sim.system.neighbours.outside)
    assert row["lost_particles"] == 0
    assert abs(row["fill_fraction"] - (0.01 * 0.02 * 0.02) / (0.02 * 0.02 * 0.03)) < 1e-9


def test_an_stl_obstacle_cuts_the_fluid(tmp_path):
    box_surface(str(tmp_path / "cube.stl"), [0.004, 0.004, 0.004], [0.012, 0.012, 0.012])
    path = tank(tmp_path, {"type": "box", "min": [0, 0, 0], "max": [0.02, 0.02, 0.03]},
                [{"type": "stl", "file": "cube.stl", "fluid": "outside"}], block_max=(0.02, 0.02, 0.02))
    scene = build_scene(load_case(path).case)
    fluid = scene.position[scene.kind == 0]
    inside_cube = np.all((fluid > 0.004) & (fluid < 0.012), axis=1)
    assert not inside_cube.any()
    assert len(fluid) == 10 * 10 * 10 - 4 * 4 * 4
    assert any("left out" in n for n in scene.notes)


@pytest.mark.parametrize("problem,expect", [
    ("open", "is not closed"),
    ("inverted", "normals point inwards"),
    ("one triangle inverted", "4 of its 12 triangles"),
    ("millimetres", "scale: 0.001"),
    ("missing", "no such file"),
])
def test_bad_moulds_are_refused(tmp_path, problem, expect):
    hi = [0.02, 0.02, 0.03]
    if problem == "open":
        box_surface(str(tmp_path / "m.stl"), [0, 0, 0], hi, drop=2)
    elif problem == "inverted":
        box_surface(str(tmp_path / "m.stl"), [0, 0, 0], hi, flip=True)
    elif problem == "one triangle inverted":
        box_surface(str(tmp_path / "m.stl"), [0, 0, 0], hi, flip_one=True)
    elif problem == "millimetres":
        box_surface(str(tmp_path / "m.stl"), [0, 0, 0], [20.0, 20.0, 30.0])
    path = tank(tmp_path, {"type": "stl", "file": "m.stl"})
    with pytest.raises(CaseError) as info:
        build_scene(load_case(path).case)
    assert expect in str(info.value) and "walls.0.file" in str(info.value)


def test_scene_errors_point_at_the_case_file(tmp_path):
    from typer.testing import CliRunner

    from csph.cli import app

    box_surface(str(tmp_path / "m.stl"), [0, 0, 0], [20.0, 20.0, 30.0])  # drawn in mm, read as m
    path = tank(tmp_path, {"type": "stl", "file": "m.stl"})
    result = CliRunner().invoke(app, ["validate", str(path)])
    assert result.exit_code == 2
    assert f"{path}:" in result.output and "walls.0.file: the mould is 30 m across" in result.output
    assert "Traceback" not in result.output


def bench_module():
    """benchmarks/stl_containment_bench.py: the torus moulds and the binary STL writer."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "stl_containment_bench.py"
    spec = importlib.util.spec_from_file_location("stl_containment_bench", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def shipped_mould():
    from pathlib import Path
    from types import SimpleNamespace

    from csph.scene.stl import read_surface

    path = Path(__file__).resolve().parents[1] / "cases" / "meshes" / "step_mould.stl"
    return read_surface(SimpleNamespace(file=str(path), translate=None, scale=0.001), 0, 0.001)


def test_inside_agrees_with_the_winding_number_on_the_shipped_mould():
    """Random points, and the d0 lattices from the mould's lower corner: at d0 = 1 mm their vertical
    rays run through the projections of the faces' diagonals and of the vertical faces' edges; at
    2 mm points lie on the faces at x = 25 mm and z = 15 mm too."""
    import pickle

    surface = shipped_mould()
    lo, hi = surface.vertices.min(axis=0), surface.vertices.max(axis=0)
    lattices = []
    for d0 in (0.001, 0.002):
        axes = [lo[a] + (np.arange(-4, round((hi[a] - lo[a]) / d0) + 4) + 0.5) * d0 for a in range(3)]
        lattices.append(np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3))
    rng = np.random.default_rng(1)
    random = lo - 0.1 * (hi - lo) + rng.random((4000, 3)) * 1.2 * (hi - lo)
    for points in (lattices[0][::7], lattices[1], random):
        expected = winding_number(points, surface.vertices, surface.faces) > 0.5
        np.testing.assert_array_equal(surface.inside(points), expected)
    assert surface.columns is surface.columns  # built once per mould
    assert pickle.loads(pickle.dumps(surface))._columns is None  # sent without it, rebuilt where used


def test_inside_agrees_with_the_winding_number_on_a_fine_torus(tmp_path):
    """A torus of 2,000 facets read from a binary STL: random points, and points straight above and
    below its vertices, whose vertical rays run through a vertex of the surface."""
    bench = bench_module()
    from csph.scene.stl import read_surface
    from types import SimpleNamespace

    vertices, faces = bench.torus_with(2000)
    path = bench.write_binary_stl(tmp_path / "torus.stl", vertices, faces)
    surface = read_surface(SimpleNamespace(file=str(path), translate=None, scale=1.0), 0, 0.002)
    assert len(surface.faces) == len(faces) > 1900
    rng = np.random.default_rng(2)
    random = bench.random_points(surface, 1500, seed=3)
    vertices = surface.vertices[rng.choice(len(surface.vertices), 800, replace=False)].copy()
    vertices[:, 2] += rng.choice([-1, 1], 800) * rng.uniform(1e-4, 0.03, 800)
    for points in (random, vertices):
        expected = winding_number(points, surface.vertices, surface.faces) > 0.5
        assert 0 < expected.sum() < len(points)
        np.testing.assert_array_equal(surface.inside(points), expected)


def test_inside_costs_far_less_than_the_facet_count_grows(tmp_path):
    """10^3 against 10^5 facets: a hundred times the facets, a few times the time per point."""
    import time

    bench = bench_module()
    from csph.scene.stl import Surface

    per_point = []
    for facets in (1000, 100_000):
        surface = Surface(*bench.torus_with(facets))
        points = bench.random_points(surface, 100_000)
        surface.inside(points[:10])  # builds the columns and loads the kernel
        best = np.inf
        for _ in range(3):
            started = time.perf_counter()
            inside = surface.inside(points)
            best = min(best, time.perf_counter() - started)
        per_point.append(best / len(points))
        # the enclosed volume from the share of the padded bounding box's random points inside
        box = np.prod((surface.vertices.max(axis=0) - surface.vertices.min(axis=0)) * 1.1)
        assert abs(inside.mean() * box / surface.volume - 1) < 0.02
    assert per_point[1] < 10 * per_point[0], per_point


def test_the_fill_measures_test_the_mould_on_fluid_particles_once(tmp_path, monkeypatch):
    from csph.analysis.fill import FillMeasures
    from csph.scene.stl import Surface

    box_surface(str(tmp_path / "box.stl"), [0, 0, 0], [0.02, 0.02, 0.03])
    case = load_case(tank(tmp_path, {"type": "stl", "file": "box.stl"})).case
    sim = Simulation(case)
    fill = FillMeasures(case, sim.scene)
    queried = []
    inside = Surface.inside
    monkeypatch.setattr(Surface, "inside", lambda self, points: queried.append(len(points)) or inside(self, points))
    row = fill.measure(sim.state, 0)
    fluid = int(np.count_nonzero(sim.state.kind[:sim.state.n_owned] == 0))
    assert fluid < sim.state.n_owned  # the walls are rows of the state too
    assert queried == [fluid]
    assert row["lost_particles"] == 0 and abs(row["fill_fraction"] - 1 / 3) < 1e-9
