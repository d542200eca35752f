"""Inlets (paper 3.5.2): the reservoir, its release and top-up, the mass balance, and the case errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from csph.engine.simulation import Simulation
from csph.scene.build import build_scene
from csph.errors import CaseError
from tests.helpers import D0, box_surface, errors, loaded, slot_case

def nozzle_case(dim3_inlet: dict, walls=None):
    return {
        "name": "nozzle", "dimension": 3,
        "particles": {"spacing": D0},
        "fluid": {"density": 1000.0, "kinematic_viscosity": 1e-3},
        "equation_of_state": {"form": "linear", "sound_speed": 20.0},
        "time": {"end": 0.01},
        "walls": walls or [],
        "inlets": [dim3_inlet],
        "output": {"every": 0.01},
    }




def volumes(sim):
    s = sim.state
    fluid = s.kind == 0
    return sim.inflow.injected_volumes()[0], sim.inflow.expected_volumes()[0], s.mass[fluid].sum() / 1000.0


def test_slot_releases_u_a_t_and_keeps_its_reservoir():
    sim = Simulation(loaded(slot_case()).case)
    reserves0 = int((sim.state.kind == 2).sum())
    assert reserves0 == 6 * 4  # 6 across the 6 mm slot, ceil(2 h / d0) + 1 = 4 layers
    layer = 0.006 * D0  # A d0
    for t in (0.0101, 0.02, 0.0333, 0.05):
        sim.advance_to(t)
        injected, expected, fluid = volumes(sim)
        # released layer by layer: within one layer of U A t at any time, and every released particle is fluid
        assert abs(injected - expected) <= layer * (1 + 1e-9), (t, injected, expected)
        assert math.isclose(fluid, injected, rel_tol=1e-12)
        assert int((sim.state.kind == 2).sum()) == reserves0
    assert math.isclose(expected, 0.5 * 0.006 * 0.05, rel_tol=1e-9)
    assert abs(injected / expected - 1) < 0.02
    # the jet fell into the box and stayed in it
    fluid = sim.state.kind == 0
    assert sim.state.position[fluid, 1].max() <= 0.05 + 1e-9 and sim.system.neighbours.outside == 0
    assert len(np.unique(sim.state.id)) == sim.state.n  # ids stay unique as layers are added


def test_profile_and_start_stop_shape_the_inflow():
    # speed ramps 0 -> 0.5 m/s over 10 ms from t = 5 ms, the inlet closes at 30 ms
    sim = Simulation(loaded(slot_case(start=0.005, stop=0.03, profile=[[0.005, 0.0], [0.015, 1.0]])).case)
    sim.advance_to(0.004)
    assert volumes(sim)[0] == 0.0 and np.all(sim.state.velocity[sim.state.kind == 2] == 0.0)
    sim.advance_to(0.05)
    injected, expected, _ = volumes(sim)
    exact = 0.006 * 0.5 * (0.5 * 0.010 + 0.015)  # ramp, then full speed to the stop
    assert abs(expected / exact - 1) < 1e-3
    assert abs(injected - exact) <= 0.006 * D0 * 1.001
    assert np.all(sim.state.velocity[sim.state.kind == 2] == 0.0)  # closed: the reservoir stands still


@pytest.mark.parametrize("inlet", [
    {"shape": "circle", "centre": [0.0, 0.0, 0.0], "direction": [0, 0, -1], "diameter": 0.004, "velocity": 1.0},
    {"shape": "rectangle", "centre": [0.0, 0.0, 0.0], "direction": [1, 1, 0], "size": [0.004, 0.006],
     "orientation": [0, 0, 1], "velocity": 1.0},
], ids=["nozzle-4-across", "oblique-gate"])
def test_3d_inlets_inject_their_area_times_speed(inlet):
    case = loaded(nozzle_case(inlet)).case
    scene = build_scene(case)
    g = scene.inlet_geometries[0]
    area = math.pi * 0.002**2 if inlet["shape"] == "circle" else 0.004 * 0.006
    # the layer's particles stand for the exit area exactly, whatever the count rounds to
    assert math.isclose(g.areas.sum(), area, rel_tol=1e-12)
    layers = (g.signed_distance(scene.position[scene.kind == 2]) + 0.5 * D0) / D0  # 0, -1, -2, ...
    assert np.all(np.abs(layers - np.round(layers)) < 1e-6) and layers.max() < 1e-6
    sim = Simulation(case)
    sim.advance_to(0.01)
    injected, expected, fluid = volumes(sim)
    assert math.isclose(expected, area * 1.0 * 0.01, rel_tol=1e-9)
    assert abs(injected / expected - 1) < 0.02, (injected, expected)
    assert math.isclose(fluid, injected, rel_tol=1e-12)
    # the released fluid moves along the inflow direction
    u = sim.state.velocity[sim.state.kind == 0].mean(axis=0)
    n = np.asarray(inlet["direction"], float) / np.linalg.norm(inlet["direction"])
    assert u @ n > 0.9 * np.linalg.norm(u)


def test_an_inlet_in_a_wall_cuts_its_hole():
    inlet = {"shape": "rectangle", "centre": [0.0, 0.01, 0.01], "direction": [1, 0, 0], "size": [0.004, 0.004],
             "velocity": 0.5}
    box = [{"type": "box", "min": [0.0, 0.0, 0.0], "max": [0.02, 0.02, 0.02], "open": ["+z"]}]
    scene = build_scene(loaded(nozzle_case(inlet, box)).case)
    wall = scene.position[scene.kind == 1]
    g = scene.inlet_geometries[0]
    in_hole = g.in_footprint(wall, 0.0) & (g.signed_distance(wall) < 0) & (g.signed_distance(wall) > -0.01)
    assert not in_hole.any()
    assert any("cut" in n for n in scene.notes)


def test_the_wall_beside_an_inlet_s_hole_closes_up_to_its_reservoir():
    """A nozzle in a closed top (d0 = 1 mm, a 4 mm slot at x = 5 mm): the wall particles d0/2 outside the opening
    stay, a spacing from the reservoir's outer particles, so no gap of 2 d0 opens beside it for a filled mould
    to leak through."""
    data = slot_case(centre=[0.005, 0.01], diameter=0.004)
    data["particles"]["spacing"] = 1e-3
    data["walls"] = [{"type": "box", "min": [0.0, 0.0], "max": [0.01, 0.01]}]
    scene = build_scene(loaded(data).case)
    g = scene.inlet_geometries[0]
    reservoir = scene.position[scene.kind == 2]
    wall = scene.position[scene.kind == 1]
    top = wall[wall[:, 1] > 0.01]  # the top wall's layers
    assert len(top) and len(reservoir)
    for x in (reservoir[:, 0].min(), reservoir[:, 0].max()):
        beside = top[np.abs(top[:, 1] - 0.01 - 0.5e-3) < 1e-9]  # the first layer above the exit
        gap = np.abs(beside[:, 0] - x).min()
        assert gap <= 1.0001e-3, gap
    assert g.in_footprint(reservoir, 0.0).all()


def test_inlet_errors():
    assert any("narrower than 3 particles" in m for m in errors(slot_case(diameter=0.002)))
    assert any("2D inlet is a slot" in m for m in errors(slot_case(shape="rectangle", size=[0.004, 0.004],
                                                                   diameter=None)))
    assert any("exactly one of velocity" in m for m in errors(slot_case(flow_rate=1e-3)))
    assert any("non-zero vector" in m for m in errors(slot_case(direction=[0, 0])))
    assert any("increasing times" in m for m in errors(slot_case(profile=[[0.01, 1.0], [0.0, 0.0]])))
    bad = nozzle_case({"shape": "rectangle", "centre": [0, 0, 0], "direction": [0, 0, 1], "size": [0.004, 0.004],
                       "orientation": [0, 1, 1], "velocity": 1.0})
    assert any("normal to the inflow direction" in m for m in errors(bad))
    empty = slot_case()
    empty.pop("inlets")
    assert any("has no fluid" in m for m in errors(empty))


def test_first_layers_out_of_a_nozzle_stay_bounded_with_csph_and_delta_sph():
    """The first layers released form a near-planar cluster whose delta-SPH renormalisation matrix is
    almost singular; with a permissive threshold its density gradient blew the jet up at t = 0.8 ms."""
    data = nozzle_case({"shape": "circle", "centre": [0.01, 0.01, 0.03], "direction": [0, 0, -1],
                        "diameter": 0.004, "velocity": 1.0},
                       [{"type": "box", "min": [0.0, 0.0, 0.0], "max": [0.02, 0.02, 0.03], "open": ["+z"]}])
    data["scheme"] = {"gradient": "csph", "density_diffusion": {"form": "delta_sph", "coefficient": 0.1},
                      "particle_shifting": {"form": "fickian"}}
    data["body_force"] = [0.0, 0.0, -9.81]
    sim = Simulation(loaded(data).case)
    sim.advance_to(0.004)
    fluid = sim.state.kind == 0
    assert fluid.sum() > 40
    assert np.abs(sim.state.velocity[fluid]).max() < 1.2
    assert np.abs(sim.state.density[fluid] / 1000.0 - 1).max() < 0.01


def test_fill_measures_of_a_slot_jet():
    from csph.analysis.fill import FillMeasures

    case = loaded(slot_case()).case
    sim = Simulation(case)
    fill = FillMeasures(case, sim.scene)
    assert [c[0] for c in fill.columns()] == ["lost_particles", "fill_fraction", "inlet0_jet_length",
                                             "inlet0_excursion", "inlet0_bend", "inlet0_front"]
    assert fill.sections == [6 * 6]  # 6 particles across the 6 mm slot, 6 layers deep
    lengths = []
    for t in (0.02, 0.04, 0.08):
        sim.advance_to(t)
        row = fill.measure(sim.state, sim.system.neighbours.outside)
        lengths.append(row["inlet0_jet_length"])
        assert row["lost_particles"] == 0
        injected = sim.inflow.injected_volumes()[0]
        assert math.isclose(row["fill_fraction"], injected / (0.04 * 0.05), rel_tol=1e-9)
    # the front falls (faster than U: gravity), then rests on the floor, 5 cm below the exit
    assert lengths[0] > 0.5 * 0.02 and lengths[1] > lengths[0]
    assert abs(lengths[2] - (0.05 - 0.5 * D0)) < 2 * D0
    # a straight 2D jet at Re = 3 lands on its axis
    assert row["inlet0_excursion"] < 0.003


def test_lost_particles_are_found_behind_every_kind_of_wall():
    from csph.analysis.fill import lost_mask

    data = slot_case()
    data["walls"] = [{"type": "box", "min": [0.0, 0.0], "max": [0.04, 0.05], "open": ["+y"]},
                     {"type": "cylinder", "centre": [0.02, 0.02], "radius": 0.005, "fluid": "outside"},
                     {"type": "plane", "point": [0.0, 0.001], "normal": [0.0, 1.0]}]
    case = loaded(data).case
    x = np.array([[0.01, 0.01],     # inside: kept
                  [-0.001, 0.01],   # beyond the closed -x face
                  [0.02, 0.021],    # inside the obstacle
                  [0.03, 0.0002],   # more than d0/2 below the plane wall
                  [0.03, 0.0008],   # pressed less than d0/2 into it: not lost
                  [0.02, 0.06],     # above the open top: not lost
                  [-0.001, 0.02]])  # beyond -x, but a wall particle
    kind = np.array([0, 0, 0, 0, 0, 0, 1], np.int8)
    lost = lost_mask(case, x, kind, np.zeros(2), np.ones(2), np.zeros(2, bool))
    assert lost.tolist() == [False, True, True, True, False, False, False]


def test_inlets_that_face_a_wall_or_open_into_a_solid_are_refused():
    facing = slot_case(centre=[0.02, 0.0], direction=[0, -1])  # on the floor, pointing into it
    with pytest.raises(CaseError) as info:
        build_scene(loaded(facing).case)
    assert "inlets.0: the inlet faces a wall" in str(info.value)
    solid = slot_case(centre=[0.02, 0.02], direction=[0, -1])
    solid["walls"].append({"type": "cylinder", "centre": [0.02, 0.02], "radius": 0.008, "fluid": "outside"})
    with pytest.raises(CaseError) as info:
        build_scene(loaded(solid).case)
    assert "inlets.0.centre: the inlet's exit at [0.02, 0.02] lies on the solid side of walls.1 (cylinder" \
        in str(info.value)


def scene_errors(data) -> str:
    with pytest.raises(CaseError) as info:
        build_scene(loaded(data).case)
    return str(info.value)


def circle_case(**inlet):
    """The slot above a round 2D container of radius 2 cm about (0.02, 0.02), whose top is y = 0.04."""
    data = slot_case(**{"centre": [0.02, 0.04], **inlet})
    data["walls"] = [{"type": "cylinder", "centre": [0.02, 0.02], "radius": 0.02, "fluid": "inside"}]
    return data


def cup_case(direction):
    """A nozzle on the open top of a round 3D cup of radius 2 cm and 3 cm tall."""
    data = nozzle_case({"shape": "circle", "centre": [0.02, 0.02, 0.03], "direction": direction, "diameter": 0.008,
                        "velocity": 1.0},
                       [{"type": "cylinder", "centre": [0.02, 0.02, 0.0], "radius": 0.02, "fluid": "inside",
                         "height": 0.03, "open": ["top"]}])
    data["particles"]["spacing"] = 0.002
    return data


BOX = "walls.0 (box [0, 0] to [0.04, 0.05], open +y)"


@pytest.mark.parametrize("data, expected", [
    # a 4 x 5 cm box open at the top, its nozzle 0.5 m away
    (slot_case(centre=[0.5, 0.5]), f"inlets.0.centre: the inlet's exit at [0.5, 0.5] lies outside the container, "
                                   f"{BOX}, so the fluid it brings would never fill it; move inlets.0.centre inside"),
    # a nozzle 1 cm above the open top: the exit must be in the container or on its surface
    (slot_case(centre=[0.02, 0.06]), f"inlets.0.centre: the inlet's exit at [0.02, 0.06] lies outside the container, "
                                     f"{BOX}"),
    (slot_case(direction=[0, 1]), f"inlets.0.direction: the inflow direction [0, 1] points out of the container, "
                                  f"{BOX}, from the exit at [0.02, 0.05]: the fluid would leave it at once"),
    (slot_case(direction=[1, 0]), f"inlets.0.direction: the inflow direction [1, 0] runs along the surface of the "
                                  f"container, {BOX}, that the exit at [0.02, 0.05] lies on"),
    (slot_case(direction=[1, -0.1]), "inlets.0.direction: the inflow direction [1, -0.1] runs along the surface"),
    (circle_case(centre=[0.02, 0.05]), "inlets.0.centre: the inlet's exit at [0.02, 0.05] lies outside the container, "
                                       "walls.0 (cylinder of radius 0.02 about [0.02, 0.02], fluid inside)"),
    (cup_case([0, 0, 1]), "inlets.0.direction: the inflow direction [0, 0, 1] points out of the container, walls.0 "
                          "(cylinder of radius 0.02 about [0.02, 0.02, 0], fluid inside, height 0.03, open top)"),
], ids=["far-outside-a-box", "above-an-open-top", "out-of-an-open-top", "along-an-open-top", "grazing-an-open-top",
        "outside-a-circle", "out-of-a-cup"])
def test_an_inlet_outside_its_container_or_pointing_out_of_it_is_refused(data, expected):
    assert expected in scene_errors(data)


def test_an_inlet_in_a_solid_is_refused_naming_the_wall(tmp_path):
    ring = circle_case(centre=[0.02, 0.02])
    ring["walls"].append({"type": "cylinder", "centre": [0.02, 0.02], "radius": 0.006, "fluid": "outside"})
    assert ("inlets.0.centre: the inlet's exit at [0.02, 0.02] lies on the solid side of walls.1 (cylinder of "
            "radius 0.006 about [0.02, 0.02], fluid outside), not in the cavity") in scene_errors(ring)
    gate = slot_case(centre=[0.02, 0.03])
    gate["walls"].append({"type": "block", "min": [0.015, 0.0], "max": [0.025, 0.035]})
    assert ("inlets.0.centre: the inlet's exit at [0.02, 0.03] lies on the solid side of walls.1 (block "
            "[0.015, 0] to [0.025, 0.035])") in scene_errors(gate)
    box_surface(str(tmp_path / "mould.stl"), [0, 0, 0], [0.02, 0.02, 0.03])
    mould = nozzle_case({"shape": "circle", "centre": [0.1, 0.1, 0.1], "direction": [0, 0, -1], "diameter": 0.004,
                         "velocity": 1.0}, [{"type": "stl", "file": str(tmp_path / "mould.stl")}])
    mould["particles"]["spacing"] = 0.001
    assert (f"inlets.0.centre: the inlet's exit at [0.1, 0.1, 0.1] lies outside the container, walls.0 (stl "
            f"{tmp_path / 'mould.stl'}, fluid inside)") in scene_errors(mould)


def test_inlets_inside_or_on_their_container_pointing_in_are_accepted():
    for data in (slot_case(),                                      # on the open top, pointing down
                 slot_case(centre=[0.01, 0.03], direction=[1, 0]),  # inside the box, pointing across
                 slot_case(direction=[0.5, -1]),                    # on the open top, oblique
                 slot_case(centre=[0.0, 0.02], direction=[1, 0]),   # in the -x wall, where it cuts its opening
                 circle_case(),                                     # on top of the round container
                 cup_case([0, 0, -1])):                             # on the open top of a round cup
        build_scene(loaded(data).case)


def test_the_cli_refuses_an_inlet_outside_the_container_and_creates_nothing(tmp_path):
    import yaml
    from typer.testing import CliRunner

    from csph.cli import app

    path = tmp_path / "case.yaml"
    path.write_text(yaml.safe_dump(slot_case(centre=[0.5, 0.5]), sort_keys=False))
    runner = CliRunner()
    for command in (["validate", str(path)], ["run", str(path), "-o", str(tmp_path / "run"), "--no-progress"]):
        result = runner.invoke(app, command)
        assert result.exit_code == 2, result.output
        assert "Traceback" not in result.output
        line = next(x for x in result.output.splitlines() if "inlets.0.centre" in x)
        assert line.startswith(f"{path}:") and "[0.5, 0.5]" in line and "walls.0 (box" in line
    assert not (tmp_path / "run").exists()


def test_a_fluid_block_reaching_into_a_solid_block_is_refused():
    data = slot_case()
    data.pop("inlets")
    data["particles"]["spacing"] = 0.05
    data["walls"] = [{"type": "box", "min": [0.0, 0.0], "max": [1.0, 1.0], "open": ["+y"]},
                     {"type": "block", "min": [0.4, 0.0], "max": [0.7, 0.8]}]
    data["fluid_blocks"] = [{"min": [0.0, 0.0], "max": [0.8, 0.4]}]  # 16 x 8 particles, 6 x 8 of them in the block
    msg = scene_errors(data)
    assert msg == ("fluid_blocks.0: the fluid block overlaps the solid walls.1 (block [0.4, 0] to [0.7, 0.8]) on "
                   "[0.4, 0] to [0.7, 0.4]: 48 of its 128 lattice points lie inside the solid or nearer than d0/2 = "
                   "0.025 m to it, where they cannot be, so the fluid would not be the block given; let the fluid "
                   "block end at the solid's surface (touching it is fine), e.g. set fluid_blocks.0.max.0 = 0.4, or "
                   "split it into blocks around the solid")
    # through the command line: located in the case file
    located = loaded(data).locate([msg])[0]
    assert located.startswith("case.yaml:") and ": fluid_blocks.0: the fluid block overlaps" in located
    data["fluid_blocks"] = [{"min": [0.0, 0.0], "max": [0.4, 0.4]}]  # touching it
    assert build_scene(loaded(data).case).counts["fluid"] == 64


def test_the_fill_fraction_counts_only_the_fluid_in_the_mould():
    from types import SimpleNamespace

    from csph.analysis.fill import FillMeasures

    data = slot_case()
    data["fluid_blocks"] = [{"min": [0.0, 0.0], "max": [0.04, 0.01]}]  # 40 x 10 particles, a fifth of the box
    case = loaded(data).case
    scene = build_scene(case)
    fluid = scene.kind == 0
    state = SimpleNamespace(n_owned=len(scene.kind), position=scene.position.copy(), kind=scene.kind,
                            mass=scene.mass, velocity=scene.velocity, id=np.arange(len(scene.kind)))
    fill = FillMeasures(case, scene)
    assert fill.measure(state, 0)["fill_fraction"] == pytest.approx(0.2, rel=1e-12)
    rows = np.flatnonzero(fluid)
    state.position[rows[:100], 1] += 0.1    # a quarter of it lifted above the open top
    state.position[rows[100:120]] += 0.5    # and some carried far outside the box
    row = fill.measure(state, 0)
    assert row["fill_fraction"] == pytest.approx(0.2 * 280 / 400, rel=1e-12)
    assert row["lost_particles"] == 0      # neither is behind a wall
    state.position[rows[120:130], 0] -= 0.02  # pushed through the -x wall: lost, and not filling
    row = fill.measure(state, 0)
    assert row["fill_fraction"] == pytest.approx(0.2 * 270 / 400, rel=1e-12) and row["lost_particles"] == 10


@pytest.mark.slow
def test_the_xpp_jet_reaches_the_floor_sooner():
    """Paper 5.1: the XPP jet falls ahead of the Newtonian one at the same eta0. Measured at D / 4 in the
    full 7 cm box with the paper's c = 8 m/s: 43.0 against 42.6 mm at t = 0.04 s."""
    from pathlib import Path

    from csph.case.loader import load_case

    cases = Path(__file__).resolve().parents[1] / "cases"
    small = ["particles.spacing=0.001", "walls.0.max=[0.02, 0.02, 0.05]", "inlets.0.centre=[0.01, 0.01, 0.05]",
             "time.end=0.04"]
    lengths = {}
    for name in ("jet_coiling", "jet_coiling_xpp"):
        sim = Simulation(load_case(cases / f"{name}.yaml", small).case)
        sim.advance_to(0.04)
        x = sim.state.position[sim.state.kind == 0]
        lengths[name] = 0.05 - x[:, 2].min()
    assert lengths["jet_coiling_xpp"] > 1.003 * lengths["jet_coiling"], lengths


def test_a_gate_fills_a_ring_cavity_without_leaks():
    """The ring_fill scene, shrunk (outer wall 16 mm) and coarse: the XPP jet from the gate crosses the
    annulus, hits the core and spreads round it; no particle gets through the curved walls."""
    from pathlib import Path

    from csph.analysis.fill import FillMeasures
    from csph.case.loader import load_case

    path = Path(__file__).resolve().parents[1] / "cases" / "ring_fill.yaml"
    case = load_case(path, ["particles.spacing=1.6e-3", "walls.0.radius=0.016", "inlets.0.centre=[-0.016, 0, 0.005]",
                            "inlets.0.size=[0.005, 0.005]", "time.end=0.005"]).case
    sim = Simulation(case)
    fill = FillMeasures(case, sim.scene)
    for t in (0.0025, 0.005):
        sim.advance_to(t)
        row = fill.measure(sim.state, sim.system.neighbours.outside)
        assert row["lost_particles"] == 0, t
    injected, expected, fluid = volumes(sim)
    assert abs(injected - expected) <= 0.005 * 0.005 * 1.6e-3 * 1.001 and math.isclose(fluid, injected, rel_tol=1e-12)
    # the melt reached the core (r_s = 8 mm) and went round it
    x = sim.state.position[sim.state.kind == 0]
    assert np.sqrt((x[:, :2] ** 2).sum(axis=1)).min() < 0.008 + 2 * 1.6e-3 and np.abs(x[:, 1]).max() > 0.008


def test_each_jet_owns_the_fluid_nearest_its_axis():
    from types import SimpleNamespace

    from csph.analysis.fill import FillMeasures

    data = slot_case()
    data["inlets"] = [dict(data["inlets"][0], centre=[0.01, 0.05]), dict(data["inlets"][0], centre=[0.03, 0.05])]
    case = loaded(data).case
    fill = FillMeasures(case, build_scene(case))
    # two straight columns on their axes from the exits down to 1.5 slot widths above the floor, falling
    # at the inlet speed: were the fluid not split between the jets, each centroid would be 1 cm off
    heights = np.arange(0.05 - 0.0005, 0.05 + 0.5 * D0 - 0.009, -0.0005)
    x = np.array([[a + da, z] for z in heights for a in (0.01, 0.03) for da in (-0.0005, 0.0005)])
    n = len(x)
    state = SimpleNamespace(n_owned=n, position=x, kind=np.zeros(n, np.int8), mass=np.full(n, 1e-3),
                            velocity=np.tile([0.0, -1.0], (n, 1)), id=np.arange(n)[::-1])  # newest at the exits
    row = fill.measure(state, 0)
    assert row["inlet0_excursion"] < 1e-9 and row["inlet1_excursion"] < 1e-9


def test_each_jet_s_length_and_front_are_its_own():
    """Two jets 1 cm apart (closer than the four radii the length looks across), one fallen 6 mm, the other
    30 mm: each inlet's jet length and front are its own jet's, the fluid split by the nearest axis
    (csph.analysis.fill.nearest_inlet), not the farthest of all the fluid."""
    from types import SimpleNamespace

    from csph.analysis.fill import FillMeasures, nearest_inlet

    data = slot_case()
    data["inlets"] = [dict(data["inlets"][0], centre=[0.015, 0.05]), dict(data["inlets"][0], centre=[0.025, 0.05])]
    case = loaded(data).case
    fill = FillMeasures(case, build_scene(case))
    falls = (0.006, 0.030)
    columns = [np.array([[a + da, z] for z in np.arange(0.0495, 0.05 - fall - 1e-9, -0.0005) for da in (-0.0005, 0.0005)])
               for a, fall in zip((0.015, 0.025), falls)]
    x = np.concatenate(columns)
    n = len(x)
    owner = nearest_inlet(x, fill.geometries)
    assert (owner == np.repeat([0, 1], [len(c) for c in columns])).all()
    state = SimpleNamespace(n_owned=n, position=x, kind=np.zeros(n, np.int8), mass=np.full(n, 1e-3),
                            velocity=np.tile([0.0, -1.0], (n, 1)), id=np.arange(n)[::-1])
    row = fill.measure(state, 0)
    for k, fall in enumerate(falls):
        assert row[f"inlet{k}_jet_length"] == pytest.approx(fall, rel=1e-9), (k, row)
        assert row[f"inlet{k}_front"] == pytest.approx(math.hypot(fall, 0.0005), rel=1e-9), (k, row)
    # one inlet: all the fluid is its jet's
    one = loaded(slot_case(centre=[0.015, 0.05])).case
    assert nearest_inlet(x, FillMeasures(one, build_scene(one)).geometries) is None
    row = FillMeasures(one, build_scene(one)).measure(state, 0)
    assert row["inlet0_jet_length"] == pytest.approx(0.030, rel=1e-9)
    assert row["inlet0_front"] == pytest.approx(math.hypot(0.030, 0.0105), rel=1e-9)


def test_lateral_kicks_are_uniform_in_the_exit_disc_and_reproducible():
    from csph.case.schema import InletPerturbation
    from csph.engine.inflow import lateral_kick

    p = InletPerturbation(amplitude=0.02, seed=7)
    axes = (np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.6, 0.8]))
    kicks = np.array([lateral_kick(p, 0, layer, 2.0, axes) for layer in range(4000)])
    normal = np.cross(axes[0], axes[1])
    assert np.abs(kicks @ normal).max() < 1e-15  # in the exit plane
    speed = np.linalg.norm(kicks, axis=1)
    assert speed.max() <= 0.04 and speed.max() > 0.039
    # uniform in the disc: mean squared radius R^2 / 2, mean zero
    assert abs((speed**2).mean() / (0.04**2 / 2) - 1) < 0.05
    assert np.abs(kicks.mean(axis=0)).max() < 0.002
    assert np.array_equal(kicks[5], lateral_kick(p, 0, 5, 2.0, axes))
    assert not np.array_equal(kicks[5], lateral_kick(p, 1, 5, 2.0, axes))  # another inlet, another draw


def test_a_perturbed_slot_gives_each_released_layer_its_kick():
    from csph.engine.inflow import lateral_kick

    plain = Simulation(loaded(slot_case()).case)
    kicked_case = loaded(slot_case(perturbation={"amplitude": 0.05, "seed": 3})).case
    kicked = Simulation(kicked_case)
    g = kicked.inflow.geometries[0]
    seen = 0
    while kicked.time < 0.012:  # layers leave at 1, 3, 5, ... ms
        before = kicked.state.id[: kicked.state.n_owned][kicked.state.kind[: kicked.state.n_owned] == 2].copy()
        layer = kicked.inflow.states[0].released_layers
        plain.step()
        kicked.step()
        s = kicked.state
        fresh = np.isin(s.id[: s.n_owned], before) & (s.kind[: s.n_owned] == 0)
        if fresh.any():
            seen += 1
            # within the step after its release the layer's lateral velocity is its kick, give or take the
            # step's acceleration (the slot's lateral axis is x)
            kick = lateral_kick(kicked_case.inlets[0].perturbation, 0, layer, 0.5, g.axes)
            lateral = s.velocity[: s.n_owned][fresh, 0]
            assert np.abs(lateral - kick[0]).max() < 0.1 * abs(kick[0]) + 1e-4, (lateral, kick)
    assert seen >= 5
    # the kicks are lateral: the injected volume is U A t as without them
    assert kicked.inflow.injected_volumes() == plain.inflow.injected_volumes() != [0.0]
