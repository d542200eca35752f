"""Conservation and integrator properties of the serial engine."""

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from csph.case.loader import load_case
from csph.case.schema import Case
from csph.engine.simulation import Simulation
from csph.io.diagnostics import measure
from csph.sph import passes
from csph.sph.neighbours import NeighbourGrid, NeighbourList

CASES = Path(__file__).resolve().parent.parent / "cases"
COARSE_DAM = ["particles.spacing=5.715e-3"]


def periodic_box_case(dim=3, n=10, **time):
    d0 = 1.0 / n
    return Case.model_validate(dict(
        name="box", dimension=dim, particles=dict(spacing=d0, smoothing_ratio=1.3),
        fluid=dict(density=1000.0, kinematic_viscosity=1e-3),
        equation_of_state=dict(form="linear", sound_speed=20.0, background_pressure=2000.0),
        scheme=dict(artificial_viscosity=dict(coefficient=0.1)),
        time=dict(end=1.0, **time), domain=dict(min=[0.0] * dim, max=[1.0] * dim, periodic=[True] * dim),
        fluid_blocks=[dict(min=[0.0] * dim, max=[1.0] * dim,
                           velocity=dict(type="uniform", value=[0.3] + [0.0] * (dim - 1)))],
        output=dict(every=1.0),
    ))


def randomise(sim, seed=0, amplitude=0.5):
    rng = np.random.default_rng(seed)
    s = sim.state
    s.velocity += amplitude * rng.normal(size=s.velocity.shape)
    s.position += 0.1 * sim.options.spacing * rng.uniform(-1, 1, size=s.position.shape)
    sim.system.evaluate()
    sim.integrator._measure()


def test_momentum_conserved_with_tsph_and_no_walls():
    sim = Simulation(periodic_box_case())
    randomise(sim)
    p0 = measure(sim.state, 1000.0)
    scale = float(np.sum(sim.state.mass * np.linalg.norm(sim.state.velocity, axis=1)))
    for _ in range(20):
        sim.step()
    p1 = measure(sim.state, 1000.0)
    for c in ("momentum_x", "momentum_y", "momentum_z"):
        assert abs(p1[c] - p0[c]) < 1e-12 * scale, c
    # and the flow did change, so the test is not vacuous
    assert abs(p1["kinetic_energy"] - p0["kinetic_energy"]) > 1e-6 * p0["kinetic_energy"]


def owned_by_id(state):
    """{id: (kind, mass)} of the owned particles, checking that no id is held twice."""
    n = state.n_owned
    ids = state.id[:n]
    assert len(np.unique(ids)) == n, "an id is held by two particles"
    return {int(i): (int(k), float(m)) for i, k, m in zip(ids, state.kind[:n], state.mass[:n])}


def test_mass_and_particles_conserved():
    """A periodic box, stirred and reordered by the neighbour search for 20 steps: the same particles by id,
    each with its kind and mass, and the total mass to the last bit."""
    sim = Simulation(periodic_box_case(dim=2, n=16))
    n = sim.state.n_owned
    sim.state.mass[:n] *= 1 + 0.01 * np.random.default_rng(1).uniform(size=n)  # each particle's its own
    randomise(sim)
    start = owned_by_id(sim.state)
    order0 = sim.state.id[: sim.state.n_owned].copy()
    m0 = float(sim.state.mass[: sim.state.n_owned].sum())
    x0 = {int(i): x.copy() for i, x in zip(order0, sim.state.position)}
    for _ in range(20):
        sim.step()
    s = sim.state
    assert owned_by_id(s) == start
    assert float(s.mass[: s.n_owned].sum()) == m0
    assert np.all(np.isfinite(s.density[: s.n_owned])) and np.all(s.density[: s.n_owned] > 0)
    assert not np.array_equal(s.id[: s.n_owned], order0)  # the rows were reordered
    # each particle moved a little from where it was (minimum image in the unit box): rows mixed up in the
    # reordering would carry positions away from their ids
    d = np.array([x - x0[int(i)] for i, x in zip(s.id, s.position[: s.n_owned])])
    moved = np.linalg.norm(d - np.round(d), axis=1)
    assert np.all(moved < 0.5 * sim.options.spacing) and moved.mean() > 1e-3 * sim.options.spacing


def test_particles_conserved_and_inflow_mass_balanced_with_an_inlet():
    """The slot inlet pouring into a box: walls keep their ids, kinds, masses and places; the fluid at the start
    stays fluid; a particle changes kind only from inlet reserve to fluid, keeping its mass; new particles take
    fresh ids; and the fluid's mass is rho0 times the volume the inlet reports injected."""
    from csph.sph.kinds import FLUID, RESERVE, WALL
    from tests.helpers import loaded, slot_case

    sim = Simulation(loaded(slot_case()).case)
    s = sim.state
    start = owned_by_id(s)
    walls0 = {int(i): x.copy() for i, x, k in zip(s.id, s.position, s.kind[: s.n_owned]) if k == WALL}
    sim.advance_to(0.012)
    s = sim.state
    end = owned_by_id(s)
    assert set(start) <= set(end), "particles were lost"
    for i, (kind0, mass0) in start.items():
        kind, mass = end[i]
        assert mass == mass0, i
        assert kind == kind0 or (kind0, kind) == (RESERVE, FLUID), (i, kind0, kind)
    new = set(end) - set(start)
    assert new and min(new) > max(start)
    assert all(end[i][0] in (RESERVE, FLUID) for i in new)
    walls = {int(i): x for i, x, k in zip(s.id, s.position, s.kind[: s.n_owned]) if k == WALL}
    assert walls.keys() == walls0.keys() and all(np.array_equal(walls[i], walls0[i]) for i in walls)
    released = sum(1 for i, (k0, _) in start.items() if (k0, end[i][0]) == (RESERVE, FLUID))
    assert released > 0
    fluid_mass = sum(m for k, m in end.values() if k == FLUID)
    injected = sim.inflow.injected_volumes()[0]
    assert injected > 0 and math.isclose(fluid_mass, 1000.0 * injected, rel_tol=1e-12)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), dim=st.sampled_from([2, 3]), alpha=st.floats(0.01, 2.0),
       beta=st.floats(0.0, 2.0))
def test_artificial_viscosity_never_adds_kinetic_energy(seed, dim, alpha, beta):
    """With only artificial viscosity acting, the power sum_i m_i u_i . a_i is never positive."""
    rng = np.random.default_rng(seed)
    n_side = 9
    k = np.arange(n_side)
    grid = np.stack(np.meshgrid(*[k] * dim, indexing="ij"), -1).reshape(-1, dim)
    d0 = 0.1
    pos = (grid + 0.5) * d0 + rng.uniform(-0.3, 0.3, grid.shape) * d0
    n = len(pos)
    vel = rng.normal(size=pos.shape)
    rho = 1000 * (1 + 0.01 * rng.normal(size=n))
    mass = np.full(n, 1000 * d0**dim)
    kind = np.zeros(n, np.int8)
    h = 1.3 * d0
    per = np.ones(dim, bool)
    g = NeighbourGrid(np.zeros(dim), np.full(dim, n_side * d0), 2.2 * h, per)
    nl = NeighbourList(g, 2 * h, 0.2 * h)
    nl.build(pos, kind, n)
    acc = np.zeros_like(pos)
    stress = np.zeros((n, 3 if dim == 2 else 6))
    passes.momentum_rate(pos, vel, np.zeros_like(vel), rho, np.zeros(n), stress, mass, kind, nl.start, nl.index, n,
                         h, g.box_length, per, 10.0, 1.0, alpha, beta, 0.0, np.zeros(dim), np.zeros((0, dim * dim)),
                         np.zeros(0, bool), acc)
    power = float(np.sum(mass[:, None] * vel * acc))
    assert np.abs(acc).max() > 0
    assert power <= 1e-12 * float(np.sum(mass[:, None] * np.abs(vel * acc)))


@pytest.mark.parametrize("integrator, evaluations_per_step", [("predictor_corrector", 2),
                                                              ("extrapolated_midpoint", 1)])
def test_the_integrators_are_second_order_in_time(integrator, evaluations_per_step):
    """Fixed steps dt, dt/2, dt/4 against dt/16 on a smooth periodic flow: error ratio near 4, with two
    evaluations a step (predictor-corrector) or one (extrapolated midpoint)."""
    def final_state(dt):
        case = periodic_box_case(dim=2, n=12, step=dt)
        case = case.model_copy(update={"time": case.time.model_copy(update={"integrator": integrator})})
        sim = Simulation(case)
        rng = np.random.default_rng(3)
        s = sim.state
        x = s.position
        s.velocity[:, 0] = 0.3 + 0.2 * np.sin(2 * np.pi * x[:, 1])
        s.velocity[:, 1] = 0.2 * np.sin(2 * np.pi * x[:, 0])
        sim.system.evaluate()
        sim.integrator._measure()
        del rng
        evaluations = sim.system.evaluations
        sim.advance_to(0.02)
        assert sim.system.evaluations - evaluations == evaluations_per_step * sim.step_count
        order = np.argsort(s.id)
        return s.position[order], s.velocity[order]

    dt0 = 2e-3
    ref_x, ref_v = final_state(dt0 / 16)
    errors = []
    for f in (1, 2, 4):
        x, v = final_state(dt0 / f)
        errors.append(np.abs(v - ref_v).max())
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 1.8), (errors, orders)


def test_the_extrapolated_midpoint_bound_on_the_negative_real_axis():
    """dt |lambda| = 2/3 bounds the extrapolated midpoint's stability for a damped mode y' = lambda y, the
    figure its viscous and relaxation limits are scaled by: run through the integrator's own extrapolation
    and midpoint update (a scalar ODE standing for one mode), it decays just inside and grows just outside."""
    from csph.engine.integrator import extrapolate_rates
    from csph.case.derived import EXTRAPOLATED_REAL_AXIS_BOUND

    def amplitude(z, steps=400):
        y, rate, previous = 1.0, np.array([-z * 1.0]), np.zeros(1)  # dt = 1, lambda = -z
        age, history_age = 0.0, None
        for _ in range(steps):
            ratio = 0.0 if history_age is None else age / (history_age - age)
            extrapolate_rates(rate, previous, 1, ratio)
            midpoint = y + 0.5 * rate[0]
            rate[0] = -z * midpoint
            y = y + rate[0]
            history_age, age = age + 1.0, 0.5
        return abs(y)

    bound = EXTRAPOLATED_REAL_AXIS_BOUND
    assert amplitude(0.97 * bound) < 1e-3
    assert amplitude(1.03 * bound) > 1e3


@pytest.mark.parametrize("case_file, overrides", [
    ("dam_break.yaml", [*COARSE_DAM, "time.end=0.02"]),
    ("taylor_green.yaml", ["particles.spacing=0.04", "time.end=0.03", "time.integrator=extrapolated_midpoint"]),
])
def test_spatial_sorting_does_not_change_the_result(monkeypatch, case_file, overrides):
    """Sorting particles by cell at each rebuild only reorders them: the same particles (by id)
    end in the same places as without sorting, to round-off. With the extrapolated midpoint and shifting,
    the shift's rebuild falls between the evaluation and the next step's predictor, so the rates must
    travel with the particles (they once did not: 1e-4 off in 10 steps of the shifted Taylor-Green vortex)."""
    from csph.engine.state import ParticleState

    def run():
        case = load_case(CASES / case_file, overrides).case
        sim = Simulation(case)
        sim.advance_to(case.time.end)
        order = np.argsort(sim.state.id)
        reordered = bool(np.any(np.diff(sim.state.id) < 0))
        return sim.system.neighbours.builds, reordered, sim.state.position[order], sim.state.velocity[order]

    builds, reordered, x_sorted, u_sorted = run()
    monkeypatch.setattr(ParticleState, "permute", lambda self, order: None)
    _, still_in_order, x_plain, u_plain = run()
    assert builds > 2 and reordered and not still_in_order
    np.testing.assert_allclose(x_sorted, x_plain, rtol=0, atol=1e-9)
    np.testing.assert_allclose(u_sorted, u_plain, rtol=0, atol=1e-7 * np.abs(u_plain).max())


def test_the_walls_past_the_active_rows_change_nothing(monkeypatch):
    """The sort puts the walls with no fluid near them last, and the passes and the integrator stop
    before them (System.active_rows). With the stress form (whose wall rows list all their neighbours
    near the fluid) the run is the same to the last bit as one that visits every row, and the tail is
    there: walls with empty rows, and only such."""
    from csph.engine.system import System

    def run():
        case = load_case(CASES / "dam_break.yaml",
                         [*COARSE_DAM, "time.end=0.02", "scheme.viscous_form=stress", "scheme.gradient=csph"]).case
        sim = Simulation(case)
        tails = []
        while sim.time < case.time.end:
            sim.step()
            s, nl = sim.state, sim.system.neighbours
            a = sim.system.active_rows
            rows = np.diff(nl.start)
            assert np.all(s.kind[a:s.n_owned] == 1) and np.all(rows[a:] == 0)
            tails.append(s.n_owned - a)
        return tails, sim.state.position.copy(), sim.state.velocity.copy(), sim.state.pressure.copy()

    tails, x, u, p = run()
    assert min(tails) > 100
    monkeypatch.setattr(System, "active_rows", property(lambda self: self.state.n_owned))
    every, x_all, u_all, p_all = run()
    assert max(every) == 0
    np.testing.assert_array_equal(x, x_all)
    np.testing.assert_array_equal(u, u_all)
    np.testing.assert_array_equal(p, p_all)


def test_wall_polymer_stress_is_the_shepard_average_of_eq_35():
    from csph.sph.groups import KernelSupport, NeighbourRows
    from csph.sph.loop_options import LoopOptions
    from csph.sph.wall_values import WallFields, WallParameters, WallValues, wall_values_kernel
    from tests.helpers import particle_set

    s = particle_set(2, False)
    n = len(s["kind"])
    rng = np.random.default_rng(5)
    tau = rng.normal(size=(n, 2, 4))
    fluid_tau = tau.copy()
    pressure = s["pressure"].copy()
    ghost = np.zeros_like(s["velocity"])
    wall_values_kernel(LoopOptions(2, polymer=True))(
        WallFields(s["position"], s["velocity"], s["density"], s["kind"]),
        NeighbourRows(s["nl"].start, s["nl"].index, n), KernelSupport(s["h"], np.zeros(2), np.zeros(2)),
        WallParameters(7.0, np.zeros(2), False),
        WallValues(pressure, ghost, tau))
    r = np.linalg.norm(s["position"][:, None] - s["position"][None], axis=-1)
    w = np.where((r < 2 * s["h"]) & (s["kind"][None, :] == 0), 2 * s["h"] - r, 0.0)
    np.fill_diagonal(w, 0.0)
    for i in np.where(s["kind"] == 1)[0]:
        want = np.einsum("j,jmc->mc", w[i], fluid_tau) / w[i].sum() if w[i].sum() > 0 else 0.0
        np.testing.assert_allclose(tau[i], want, rtol=1e-12, atol=1e-12)
    fluid = s["kind"] == 0
    np.testing.assert_array_equal(tau[fluid], fluid_tau[fluid])


def test_conformation_check_finds_the_bad_particle():
    from csph.sph.polymer import conformation_check

    n, g0, lam = 5, 100.0, 0.2
    params = np.array([[g0, lam, 1.0, 0.0, 0.0]])
    tau = np.zeros((n, 1, 4))
    L = np.zeros((n, 4))
    kind = np.zeros(n, np.int8)
    assert conformation_check(tau, params, L, kind, n)[0] == -1
    tau[3, 0, 1] = -1.5 * g0  # c_yy = 1 + tau_yy / G0 < 0
    L[3, 1] = 10.0  # du/dy = 10 1/s: Wi = lam sqrt(2 D:D) = 0.2 * 10
    i, mode, wi = conformation_check(tau, params, L, kind, n)
    assert (i, mode) == (3, 0) and wi == pytest.approx(2.0)
    kind[3] = 1  # walls are not checked
    assert conformation_check(tau, params, L, kind, n)[0] == -1


def test_newtonian_runs_carry_no_polymer_stress():
    sim = Simulation(load_case(CASES / "dam_break.yaml", COARSE_DAM).case)
    assert sim.state.polymer_stress is None and not hasattr(sim.state, "polymer_stress_rate")
    ve = Simulation(load_case(CASES / "xpp_melt.yaml", []).case)
    assert ve.state.polymer_stress.shape == (ve.state.n, 2, 4)
    ve.step()
    fluid = ve.state.kind == 0
    assert np.abs(ve.state.polymer_stress[fluid]).max() > 0
