"""Implicit solvent viscosity (time.viscosity: implicit): the operator is the explicit viscous term, the solves
invert it, the step is second order in time and L-stable, start-up Poiseuille keeps its accuracy at steps
far above the explicit viscous limit, bad input and a solve that fails are stopped with the field named."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from csph.bench import bench_case
from csph.case import modal
from csph.case.derived import derive
from csph.case.loader import load_case
from csph.engine.simulation import Simulation
from csph.sph.kinds import FLUID, WALL
from tests.helpers import CASES, case_errors, poiseuille_error

ROOT = CASES.parent


# the moving-plate Couette case at 10 across: walls at rest and moving (the operator's affine part)
COUETTE = ["particles.spacing=1e-4", "domain.max=[1.2e-3, 1.3e-3]", "walls.1.max=[1.2e-3, 1.3e-3]",
           "fluid_blocks.0.max=[1.2e-3, 1.0e-3]"]


def couette_case(*overrides):
    return load_case(CASES / "couette_moving_wall.yaml", [*COUETTE, *overrides]).case


def run_couette(out, *overrides):
    sets = [a for o in [*COUETTE, "time.viscosity=implicit", *overrides] for a in ("--set", o)]
    return subprocess.run([sys.executable, "-m", "csph", "run", str(CASES / "couette_moving_wall.yaml"),
                           "--output", str(out), *sets], capture_output=True, text=True, cwd=ROOT, timeout=600)


def random_state(sims, seed=3):
    """The same random velocity for every particle of each simulation (walls included, as if they moved)."""
    rng = np.random.default_rng(seed)
    s0 = sims[0].state
    velocity = rng.normal(size=s0.velocity.shape) * 1e-5
    for sim in sims:
        s = sim.state
        assert np.array_equal(s.id, s0.id)
        s.velocity[:] = velocity
    return velocity


@pytest.mark.parametrize("source, form, gradient", [
    ("couette", "morris", "tsph"), ("couette", "stress", "csph"), ("couette", "split", "kgc"),
    ("box3d", "morris", "tsph"), ("box3d", "stress", "csph"), ("box3d_mirror", "stress", "csph")])
def test_the_operator_is_the_explicit_viscous_term(source, form, gradient):
    """A(u) = L u + b of the solver equals the explicit rates' acceleration with the solvent's term less the
    acceleration without it, at the same state (random velocities, walls moving too)."""
    if source == "couette":
        cases = [couette_case(f"scheme.viscous_form={form}", f"scheme.gradient={gradient}", f"time.viscosity={v}")
                 for v in ("explicit", "implicit")]
    else:
        cases = []
        for v in ("explicit", "implicit"):
            data = bench_case(3000, gradient=gradient, viscous_form=form).model_dump(exclude_unset=True)
            data["time"]["viscosity"] = v
            data["fluid"]["kinematic_viscosity"] = 1e-2
            if source == "box3d_mirror":  # the walls' ghost velocities at their mirror points
                data["wall_particles"] = {"treatment": "mirror"}
            cases.append(type(bench_case(10)).model_validate(data))
    explicit, implicit = (Simulation(c) for c in cases)
    random_state([explicit, implicit])
    explicit.system.evaluate()
    implicit.system.evaluate()
    s = implicit.state
    solver = implicit.system.viscous_solver
    solver.prepare()
    operator = solver.vector("test")
    solver.apply_affine(s.velocity, operator)
    fluid = s.kind[: s.n_owned] == FLUID
    viscous = (explicit.state.acceleration - s.acceleration)[: s.n_owned][fluid]
    got = operator[fluid]
    total = np.abs(explicit.state.acceleration[: s.n_owned][fluid]).max()
    assert np.abs(viscous).max() > 1e-6 * total
    # to round-off of the accelerations whose difference it is (pressure and gravity are the larger part)
    assert np.abs(got - viscous).max() <= 1e-13 * total
    # A = L + b, b from the walls' velocity and, with mirror walls, from the limits on their ghost velocities at
    # the prepared state (frozen there, so that A stays affine): zero with every wall at rest and nothing limited
    linear = solver.vector("test_linear")
    solver.apply(s.velocity, linear)
    assert np.abs(linear[fluid] - got).max() > 1e-3 * np.abs(got).max()
    s.velocity[s.kind == WALL] = 0.0
    solver.prepare()
    solver.apply(s.velocity, linear)
    solver.apply_affine(s.velocity, operator)
    constant = solver.vector("test_constant")
    solver.apply_affine(np.zeros_like(s.velocity), constant)
    if solver.mirror_limited:  # random velocities: the fits overshoot their neighbours' range
        assert np.abs(constant[fluid]).max() > 0.0
        assert np.abs(operator[fluid] - constant[fluid] - linear[fluid]).max() <= 1e-12 * np.abs(linear[fluid]).max()
    else:
        assert np.array_equal(operator[fluid], linear[fluid]) and not constant[fluid].any()


@pytest.mark.parametrize("source", ["taylor_green", "couette_stress"])
def test_the_solve_inverts_the_shifted_operator(source):
    """(I - theta dt L) x = rhs to the tolerance, by conjugate gradients without walls and BiCGSTAB with them."""
    if source == "taylor_green":
        case = load_case(CASES / "taylor_green.yaml", ["particles.spacing=0.04", "time.viscosity=implicit",
                                                       "time.viscous_tolerance=1e-10"]).case
    else:
        case = couette_case("scheme.viscous_form=stress", "scheme.gradient=csph", "time.viscosity=implicit",
                            "time.viscous_tolerance=1e-10")
    sim = Simulation(case)
    solver = sim.system.viscous_solver
    assert solver.method == ("cg" if source == "taylor_green" else "bicgstab")
    random_state([sim])
    sim.system.evaluate()
    solver.prepare()
    s = sim.state
    fluid = s.kind[: s.n_owned] == FLUID
    theta_dt = 50 * sim.options.viscous_limit  # far beyond the explicit limit
    rhs = solver.vector("test_rhs")
    rhs[:] = s.velocity[: s.n_owned]
    x = solver.vector("test_x")
    x[:] = 0.0
    guess_operator = solver.vector("test_guess")
    solver.apply_affine(x, guess_operator)
    iterations = solver.solve(theta_dt, rhs, x, guess_operator, "test")
    assert 1 <= iterations < 100
    check = solver.vector("test_check")
    solver.apply_affine(x, check)
    residual = x[fluid] - theta_dt * check[fluid] - rhs[fluid]
    assert np.linalg.norm(residual) <= 1e-10 * np.linalg.norm(rhs[fluid]) * 1.0001
    # A x from the residual, without an application, to round-off
    from_residual = solver.vector("test_from_residual")
    solver.solution_operator(theta_dt, rhs, x, from_residual)
    assert np.abs(from_residual[fluid] - check[fluid]).max() <= 1e-9 * np.abs(check[fluid]).max()


def test_the_implicit_step_is_second_order_and_l_stable():
    """The implicit-explicit step on y' = A y (csph.case.modal): |R(z)| <= 1 on the negative axis, R -> 0 as
    z -> -inf (stiff modes are damped, not flipped), and global order 2 for both integrators on a coupled
    system."""
    for z in (-1e-3, -0.5, -2.0, -10.0, -1e2, -1e4):
        r = modal.implicit_step_matrix(np.array([[[z]]]), 1.0, "predictor_corrector")[0, 0, 0]
        assert r == pytest.approx((1 + 5 * z / 12) / ((1 - z / 4) * (1 - z / 3)), rel=1e-12)
        assert abs(r) <= 1.0
    assert abs(modal.implicit_step_matrix(np.array([[[-1e8]]]), 1.0, "predictor_corrector")[0, 0, 0]) < 1e-7
    a = np.array([[-40.0, 1.0], [-3.0, -0.5]])  # a stiff solvent entry, coupled
    w, v = np.linalg.eig(a)
    y0 = np.array([1.0, 0.3])
    exact = (v @ np.diag(np.exp(w)) @ np.linalg.solve(v, y0)).real
    for integrator in ("predictor_corrector", "extrapolated_midpoint"):
        errors = []
        for steps in (40, 80, 160):
            dt = 1.0 / steps
            g = modal.implicit_step_matrix(a[None], dt, integrator)[0]
            if integrator == "predictor_corrector":
                y = y0.copy()
                for _ in range(steps):
                    y = g @ y
            else:
                ae = a.copy()
                ae[0, 0] = 0.0
                back = [(v @ np.diag(np.exp(-t * dt * w)) @ np.linalg.solve(v, y0)).real for t in (0.5, 1.5)]
                y = np.concatenate([y0, dt * ae @ back[0], dt * ae @ back[1]])
                for _ in range(steps):
                    y = g @ y
                y = y[:2]
            errors.append(np.abs(y - exact).max())
        orders = [math.log2(errors[k] / errors[k + 1]) for k in range(2)]
        assert min(orders) > 1.8, (integrator, errors)


def test_the_elastic_limit_of_the_implicit_step_is_the_modal_bound():
    """With no solvent damping the implicit step's elastic limit is finite; the modal problem is stable at
    0.9 of it and unstable at 1.1 (an Oldroyd-B fluid at beta0 = 0.001)."""
    h, viscous_factor = 1e-4, 0.125
    k = 2 / (viscous_factor * h**2)
    for integrator in ("predictor_corrector", "extrapolated_midpoint"):
        bound = modal.largest_stable_step(k, 1e-9, [1.0], [0.01], integrator, samples=201, implicit_solvent=True)
        assert modal.spectral_radius(0.9 * bound, k, 1e-9, [1.0], [0.01], integrator, 201, True) <= 1 + 1e-12
        assert modal.spectral_radius(1.1 * bound, k, 1e-9, [1.0], [0.01], integrator, 201, True) > 1 + 1e-9
    case = load_case(CASES / "poiseuille_oldroyd_b.yaml", ["time.viscosity=implicit"]).case
    d = derive(case)
    assert "viscous" not in d.limits and d.implicit_viscosity
    explicit = derive(load_case(CASES / "poiseuille_oldroyd_b.yaml").case)
    assert d.dt_elastic >= explicit.dt_elastic


def test_startup_poiseuille_keeps_its_accuracy_far_above_the_viscous_limit():
    """Start-up Poiseuille at 20 across (Morris et al. 1997): the implicit run at the acoustic limit (13 times
    the explicit viscous limit) has the explicit run's error to within 0.05 % of u_max, in a twentieth of the
    steps (the explicit run's step is also cut to land on the output times); the extrapolated midpoint too."""
    sims = []
    explicit = poiseuille_error(20, sims=sims)
    implicit = poiseuille_error(20, "time.viscosity=implicit", sims=sims)
    extrapolated = poiseuille_error(20, "time.viscosity=implicit", "time.integrator=extrapolated_midpoint", sims=sims)
    assert explicit < 0.015
    assert abs(implicit - explicit) < 5e-4 and abs(extrapolated - explicit) < 5e-4
    assert sims[1].dt > 12 * sims[1].options.viscous_limit
    assert sims[1].step_count * 15 < sims[0].step_count


def test_startup_poiseuille_is_second_order_in_the_step():
    """At fixed steps of 8, 4 and 2 times the explicit viscous limit (the first at the acoustic limit), the
    velocity at t = 0.045 s against a run at a sixteenth of the first converges at order 1.7 or more
    (measured: 2.3 and 2.1; errors 0.36, 0.07 and 0.017 % of u_max)."""
    d0 = 1e-4
    base = ["particles.spacing=1e-4", f"domain.max=[{12 * d0!r}, 1e-3]", f"fluid_blocks.0.max=[{12 * d0!r}, 1e-3]",
            "time.viscosity=implicit", "time.viscous_tolerance=1e-10", "scheme.particle_shifting.form=none"]
    limit = derive(load_case(CASES / "poiseuille_newtonian.yaml", base).case).dt_acoustic
    dt0 = 0.045 / math.ceil(0.045 / limit)

    def velocity(dt):
        sim = Simulation(load_case(CASES / "poiseuille_newtonian.yaml", [*base, f"time.step={dt!r}"]).case)
        sim.advance_to(0.045)
        order = np.argsort(sim.state.id)
        return sim.state.velocity[order][sim.state.kind[order] == FLUID]

    reference = velocity(dt0 / 16)
    errors = [np.abs(velocity(dt0 / m) - reference).max() for m in (1, 2, 4)]
    orders = [math.log2(errors[k] / errors[k + 1]) for k in range(2)]
    assert min(orders) > 1.7, errors


def test_a_solve_that_does_not_converge_stops_the_run_with_exit_code_3(tmp_path):
    out = tmp_path / "run"
    done = run_couette(out, "time.viscous_max_iterations=1", "time.viscous_tolerance=1e-12", "time.end=0.01")
    assert done.returncode == 3, done.stderr
    assert "Traceback" not in done.stderr
    assert "viscous-solve" in done.stderr and "time.viscous_max_iterations" in done.stderr
    assert "step 1," in done.stderr


def test_an_implicit_run_records_its_iterations_in_the_diagnostics(tmp_path):
    from csph.io.diagnostics import read_diagnostics

    out = tmp_path / "run"
    done = run_couette(out, "time.end=0.05")
    assert done.returncode == 0, done.stderr
    rows = read_diagnostics(out / "diagnostics.csv")
    assert np.all(rows["viscous_iterations"][1:] >= 1) and np.all(rows["viscous_residual"][1:] <= 1e-6)
    assert np.all(rows["viscous_residual"][1:] > 0)


@pytest.mark.parametrize("override, field", [
    ("time.viscous_tolerance=0.5", "time.viscous_tolerance"),
    ("time.viscous_tolerance=nan", "time.viscous_tolerance"),
    ("time.viscous_tolerance=0", "time.viscous_tolerance"),
    ("time.viscous_max_iterations=0", "time.viscous_max_iterations"),
    ("time.viscosity=semi", "time.viscosity"),
])
def test_bad_solver_settings_are_case_errors(override, field):
    errors = case_errors(load_case_data("poiseuille_newtonian.yaml"), [override])
    assert any(field in e for e in errors), errors


def load_case_data(name):
    import yaml

    return yaml.safe_load((CASES / name).read_text())


def test_a_fixed_step_above_the_acoustic_limit_is_refused_with_implicit_viscosity():
    data = load_case_data("poiseuille_newtonian.yaml")
    limit = derive(load_case(CASES / "poiseuille_newtonian.yaml", ["time.viscosity=implicit"]).case).dt_acoustic
    assert not case_errors(data, ["time.viscosity=implicit", f"time.step={0.9 * limit!r}"])
    errors = case_errors(data, ["time.viscosity=implicit", f"time.step={1.2 * limit!r}"])
    assert any("time.step" in e and "acoustic" in e for e in errors), errors
    # the explicit run refuses the same step for its viscous limit
    assert any("viscous" in e for e in case_errors(data, [f"time.step={0.9 * limit!r}"]))


def test_validate_shows_the_viscous_limit_removed_by_the_solve():
    done = subprocess.run([sys.executable, "-m", "csph", "validate", str(CASES / "poiseuille_oldroyd_b.yaml"),
                           "--set", "time.viscosity=implicit"], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stderr
    text = " ".join(done.stdout.split())
    assert "removed by the implicit solve" in text


def test_a_fluid_without_solvent_has_no_viscous_limit_and_nothing_to_solve():
    """beta0 = 0 (an upper-convected Maxwell fluid): no viscous limit, explicit or implicit; asking for implicit
    viscosity is a warning naming the field, and the run steps explicitly."""
    from csph.case.checks import check_case

    loaded = load_case(CASES / "poiseuille_oldroyd_b.yaml", ["fluid.solvent_ratio=0", "time.viscosity=implicit"])
    errors, warnings = check_case(loaded)
    assert not errors
    assert any("time.viscosity" in w and "nothing to solve" in w for w in warnings), warnings
    d = derive(loaded.case)
    assert "viscous" not in d.limits and math.isinf(d.dt_viscous)
    assert "viscous" not in derive(load_case(CASES / "poiseuille_oldroyd_b.yaml", ["fluid.solvent_ratio=0"]).case).limits
    sim = Simulation(loaded.case)
    assert sim.system.viscous_solver is None
    sim.step()
    assert np.isfinite(sim.state.velocity).all()
