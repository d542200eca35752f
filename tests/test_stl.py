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
    ("millimetres", "scale: 0.001"),
    ("missing", "no such file"),
])
def test_bad_moulds_are_refused(tmp_path, problem, expect):
    hi = [0.02, 0.02, 0.03]
    if problem == "open":
        box_surface(str(tmp_path / "m.stl"), [0, 0, 0], hi, drop=2)
    elif problem == "inverted":
        box_surface(str(tmp_path / "m.stl"), [0, 0, 0], hi, flip=True)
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
