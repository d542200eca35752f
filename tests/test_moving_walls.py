"""Walls that move (block walls with a motion): start-up Couette flow against its exact series, the
prescribed kinematics, neighbour lists that never miss a pair beside a moving wall, what the fluid
measures count as lost, and the case errors."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from csph.analysis import references
from csph.analysis.fill import lost_mask
from csph.case.loader import load_case
from csph.engine.simulation import Simulation
from csph.sph.kinds import FLUID, WALL
from tests.helpers import VALID, case_errors, loaded

CASES = Path(__file__).resolve().parents[1] / "cases"
U, L, NU = 2.5e-5, 1e-3, 1e-6  # cases/couette_moving_wall.yaml: plate speed, gap, viscosity


def couette_startup(y, t):
    """Fluid between a resting plate (y = 0) and one that starts at U (y = L) at t = 0, from rest."""
    return references.couette_startup(y, t, L, NU, U)


def couette_errors(n_across, times):
    """Worst |u - u_exact| / U over the fluid at each time, with the paper's eq. (35) walls (the case's mirror
    walls: tests/test_mirror_walls.py)."""
    d0 = L / n_across
    sim = Simulation(load_case(CASES / "couette_moving_wall.yaml", [
        f"particles.spacing={d0!r}", f"domain.max=[{12 * d0!r}, {L + 4 * d0!r}]",
        f"walls.1.max=[{12 * d0!r}, {L + 4 * d0!r}]", f"fluid_blocks.0.max=[{12 * d0!r}, {L!r}]",
        "wall_particles.treatment=paper"]).case)
    errors = []
    for t in times:
        sim.advance_to(t)
        s = sim.state
        fluid = s.kind[: s.n_owned] == FLUID
        y = s.position[: s.n_owned][fluid, 1]
        u = s.velocity[: s.n_owned][fluid, 0]
        errors.append(float(np.abs(u - couette_startup(y, t)).max() / U))
    plate = (s.kind[: s.n_owned] == WALL) & (s.position[: s.n_owned, 1] > L)
    assert np.all(s.velocity[: s.n_owned][plate, 0] == U)
    return np.asarray(errors), sim


def test_the_exact_couette_series_starts_at_rest_and_ends_linear():
    y = np.linspace(0.0, L, 11)[1:-1]
    assert np.abs(couette_startup(y, 1e-9)).max() < 0.02 * U  # Gibbs wiggles only, near the plate
    assert np.allclose(couette_startup(y, 10.0), U * y / L, rtol=0, atol=1e-9 * U)


def test_startup_couette_under_a_sliding_block_and_first_order_in_space():
    times = [0.05, 0.1, 0.2, 0.5, 1.0]
    coarse, _ = couette_errors(10, times)
    fine, sim = couette_errors(20, times)
    # measured: 1.65 % at t = 0.05 s, 0.82 % steady at 10 across; 1.04 % and 0.45 % at 20; 0.59 %, 0.24 % at 40
    assert fine.max() < 0.0125, fine
    assert fine[-1] < 0.006, fine
    order = np.log2(coarse[-1] / fine[-1])
    assert order > 0.7, (coarse, fine)
    # the plate moved with its velocity the whole time, and along x only
    s = sim.state
    plate = (s.kind[: s.n_owned] == WALL) & (s.position[: s.n_owned, 1] > L)
    assert np.all(s.velocity[: s.n_owned][plate, 1] == 0)


def gate_case(**motion):
    data = copy.deepcopy(VALID)  # a 1 m box tank half full of water, d0 = 0.05 m
    data["time"]["end"] = 0.2
    data["equation_of_state"]["sound_speed"] = 40.0
    data["fluid_blocks"] = [{"min": [0.0, 0.0], "max": [0.5, 0.5]}]
    data["walls"].append({"type": "block", "min": [0.5, 0.0], "max": [0.65, 0.8],
                          "motion": {"velocity": [0.0, 2.0], **motion}})
    return data


def test_a_gate_moves_by_its_velocity_between_start_and_end_and_keeps_its_shape():
    case = loaded(gate_case(start=0.02, end=0.07)).case
    sim = Simulation(case)
    s = sim.state
    gate = np.flatnonzero(s.wall_motion[: s.n_owned] == 0)
    ids = np.sort(s.id[gate])
    start = s.position[gate][np.argsort(s.id[gate])].copy()
    assert len(gate) == 3 * 16  # 3 x 16 particles on the d0 lattice filling [0.5, 0.65] x [0, 0.8]
    assert np.all(s.velocity[gate] == 0)  # at rest at t = 0: the motion starts at 0.02 s
    largest_dt = 0.0
    while sim.time < 0.1:
        largest_dt = max(largest_dt, sim.step())
    s = sim.state
    rows = np.flatnonzero(np.isin(s.id[: s.n_owned], ids))
    now = s.position[rows][np.argsort(s.id[rows])]
    moved = now - start
    # the velocity is the motion's at the middle of each step: at each switch the distance is off by at most
    # half a step's travel
    assert np.abs(moved[:, 1] - 2.0 * 0.05).max() <= 2.0 * largest_dt
    assert np.ptp(moved[:, 1]) < 1e-12 and np.abs(moved[:, 0]).max() == 0  # rigidly, straight up
    assert np.all(s.velocity[rows] == 0)  # at rest again after 0.07 s
    assert np.all(s.kind[rows] == WALL)


def test_the_neighbour_list_beside_a_moving_gate_never_misses_a_pair():
    sim = Simulation(loaded(gate_case()).case)
    support = sim.options.support
    builds = sim.system.neighbours.builds
    for _ in range(60):
        sim.step()
        s = sim.state
        nl = sim.system.neighbours
        n = s.n_owned
        x = s.position[:n]
        tree = cKDTree(x)
        for i, j in tree.query_pairs(support * (1 - 1e-9)):
            for a, b in ((i, j), (j, i)):
                if s.kind[a] != FLUID and s.kind[b] != FLUID:
                    continue  # wall rows list only their fluid neighbours, and fluid rows list walls
                if s.kind[a] != FLUID:
                    continue
                assert b in nl.index[nl.start[a]: nl.start[a + 1]], (a, b)
    # the gate (2 m/s) moved 3.6 skins past the resting fluid: a list lasts at most one skin of relative motion
    travel = 2.0 * sim.time
    assert sim.system.neighbours.builds - builds >= int(travel / sim.system.neighbours.skin)


def test_fluid_inside_a_moving_block_where_it_is_now_counts_as_lost():
    case = loaded(gate_case()).case
    x = np.array([[0.55, 0.2], [0.55, 0.9], [0.3, 0.2]])
    kind = np.zeros(3, dtype=np.int8)
    args = (case, x, kind, np.array([-1.0, -1.0]), np.array([2.0, 2.0]), np.zeros(2, bool))
    assert lost_mask(*args, time=0.0).tolist() == [True, False, False]
    # after 0.2 s at 2 m/s the gate spans y in [0.4, 1.2]
    assert lost_mask(*args, time=0.2).tolist() == [False, True, False]


@pytest.mark.parametrize("change,message", [
    ({"max": [0.55, 0.8]}, "thinner than the 3 wall layers"),
    ({"motion": {"velocity": [0.0, 50.0]}}, "not below the sound speed"),
    ({"motion": {"velocity": [0.0, 1.0], "start": 0.1, "end": 0.05}}, "end must be after start"),
    ({"motion": {"velocity": [0.0, 1.0, 0.0]}}, "has 3 entries but the case is 2D"),
])
def test_bad_block_walls_are_case_errors(change, message):
    data = gate_case()
    data["walls"][1].update(change)
    errors = case_errors(data)
    assert any(message in e for e in errors), errors
    assert any("walls.1" in e for e in errors), errors
