"""The cheap runs of the stability matrix (docs/stability.md): each either stays bounded or is stopped
by the blow-up guard with the check that limits it, never silent garbage."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from csph.cli import app

CASES = Path(__file__).resolve().parents[1] / "cases"


@pytest.mark.parametrize("case,sets,check", [
    # Ma = 0.3 on the dam break: 10.3 % compression at the wall's foot at t = 0.065 s
    ("dam_break.yaml", ["equation_of_state.sound_speed=3.53"], "density-error"),
    # the same with one evaluation a step: the guard's measures come from the midpoint evaluation
    ("dam_break.yaml", ["equation_of_state.sound_speed=3.53", "time.integrator=extrapolated_midpoint"], "density-error"),
    # h = d0 on the Taylor-Green vortex at 25 across, with shifting leaving particles in voids alone
    # (free_surface=divergence; the confined case's default, auto, shifts them and the run finishes) and the
    # fluid volume left free (held, as auto holds it, the run finishes): the particles clump at the
    # stagnation points by t = 0.12 s
    ("taylor_green.yaml", ["particles.smoothing_ratio=1.0", "particles.spacing=0.04", "time.end=0.5",
                           "scheme.particle_shifting.free_surface=divergence", "scheme.fluid_volume=free"],
     "density-error"),
])
def test_extreme_runs_are_stopped_by_the_guard_with_their_cause(tmp_path, case, sets, check):
    args = ["run", str(CASES / case), "-o", str(tmp_path / "run"), "--no-progress"]
    for s in sets:
        args += ["--set", s]
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 3, r.output
    assert f"({check})" in r.output and "Mach number" in r.output and "Crash snapshot" in r.output


@pytest.mark.parametrize("case,sets,largest", [
    # Ma = 0.1 on the dam break, before the surge reaches the far wall: 1.9 % at most (at the impact, t = 0.23 s,
    # the guard stops it: docs/stability.md)
    ("dam_break.yaml", ["equation_of_state.sound_speed=10.6", "time.end=0.15"], 0.03),
    ("dam_break.yaml", ["equation_of_state.sound_speed=10.6", "time.end=0.15", "time.integrator=extrapolated_midpoint"],
     0.03),
    # We = 100 in the start-up Oldroyd-B channel, CSPH: bounded, 1.4e-4
    ("poiseuille_oldroyd_b.yaml", ["fluid.modes.0.relaxation_time=4000", "particles.spacing=1e-4",
                                   "domain.max=[1.2e-3, 1.0e-3]", "fluid_blocks.0.max=[1.2e-3, 1.0e-3]",
                                   "scheme.gradient=csph", "time.end=0.2"], 0.01),
    # the same with the log-conformation update
    ("poiseuille_oldroyd_b.yaml", ["fluid.modes.0.relaxation_time=4000", "particles.spacing=1e-4",
                                   "domain.max=[1.2e-3, 1.0e-3]", "fluid_blocks.0.max=[1.2e-3, 1.0e-3]",
                                   "scheme.gradient=csph", "scheme.polymer_stress_form=log_conformation",
                                   "time.end=0.2"], 0.01),
    # Re = 0.01 in the start-up Newtonian channel at 20 across: 1e-5 (and 1.23 % from the analytic flow)
    ("poiseuille_newtonian.yaml", ["fluid.kinematic_viscosity=1.58e-6", "particles.spacing=5e-5",
                                   "domain.max=[6e-4, 1e-3]", "fluid_blocks.0.max=[6e-4, 1e-3]"], 0.001),
])
def test_moderate_runs_stay_bounded(tmp_path, case, sets, largest):
    from csph.io.diagnostics import read_diagnostics

    args = ["run", str(CASES / case), "-o", str(tmp_path / "run"), "--no-progress"]
    for s in sets:
        args += ["--set", s]
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, r.output
    diag = read_diagnostics(tmp_path / "run" / "diagnostics.csv")
    assert diag["max_density_error"].max() < largest
    assert diag["lost_particles"].max() == 0


# --- the viscoelastic step limit on the modal problem (csph.case.modal, docs/stability.md) ---------------------

def modal_parameters(case_file, sets, integrator):
    """(K_max, nu_s, [G_m / rho0], [lambda_m]) of a case's linearised modal problem, and its derived limits."""
    from csph.case.derived import derive, mode_parameters, solvent_kinematic_viscosity
    from csph.case.loader import load_case

    case = load_case(CASES / case_file, list(sets) + [f"time.integrator={integrator}"]).case
    d = derive(case)
    rows = mode_parameters(case.fluid)
    k_max = 2.0 / (case.time.viscous_factor * d.h**2)
    return (k_max, solvent_kinematic_viscosity(case.fluid), list(rows[:, 0] / case.fluid.density),
            list(rows[:, 1])), d


MODAL_CASES = [
    ("two_inlet.yaml", []),                                   # beta0 0.3, XPP, D/8: the solvent limit binds
    ("two_inlet.yaml", ["particles.spacing=1e-3"]),           # D/4
    ("poiseuille_xpp.yaml", []),
    ("poiseuille_oldroyd_b.yaml", []),
    ("jet_coiling_xpp.yaml", []),
    ("cylinder_channel_oldroyd_b.yaml", []),                  # beta0 0.2
    # beta0 0.01 and a stiff polymer: the elastic wave binds
    ("poiseuille_oldroyd_b.yaml", ["fluid.solvent_ratio=0.01", "fluid.modes.0.relaxation_time=1"]),
    ("poiseuille_oldroyd_b.yaml", ["fluid.solvent_ratio=0.001", "fluid.modes.0.relaxation_time=1"]),
    # a fast relaxation: the relaxation limit binds
    ("poiseuille_oldroyd_b.yaml", ["fluid.modes.0.relaxation_time=1e-4"]),
]


@pytest.mark.parametrize("integrator", ["predictor_corrector", "extrapolated_midpoint"])
@pytest.mark.parametrize("case,sets", MODAL_CASES)
def test_viscoelastic_step_limit_is_stable_and_below_the_modal_bound(case, sets, integrator):
    from csph.case.modal import largest_stable_step, spectral_radius

    (k_max, nu_s, elastic, relaxation), d = modal_parameters(case, sets, integrator)
    bound = largest_stable_step(k_max, nu_s, elastic, relaxation, integrator, samples=151, iterations=30)
    # the bound is sharp: stable at 0.9 of it, unstable at 1.1
    assert spectral_radius(0.9 * bound, k_max, nu_s, elastic, relaxation, integrator, 401) <= 1.0 + 1e-12
    assert spectral_radius(1.1 * bound, k_max, nu_s, elastic, relaxation, integrator, 401) > 1.0 + 1e-6
    # the derived limits without the acoustic and force ones (which the modal problem leaves out) stay below it
    step = min(v for k, v in d.limits.items() if k in ("viscous", "relaxation", "elastic"))
    assert step <= bound
    assert spectral_radius(step, k_max, nu_s, elastic, relaxation, integrator, 401) <= 1.0 + 1e-12
    if d.dt_elastic == step:
        # where the elastic wave binds, its limit is within 0.75 of the bound (0.79 to 0.98 on the grid of
        # docs/stability.md)
        assert step >= 0.75 * bound
    if not sets:
        # the shipped cases: the solvent limit binds and is the bound itself, so 1.1 times it is unstable
        assert step == d.dt_viscous
        assert step > 0.95 * bound
        assert spectral_radius(1.1 * step, k_max, nu_s, elastic, relaxation, integrator, 401) > 1.0 + 1e-6
    # the viscous limit is the solvent's
    scale = 1.0 if integrator == "predictor_corrector" else 1.0 / 3.0
    assert d.dt_viscous == pytest.approx(scale * 0.125 * d.h**2 / nu_s)


def test_two_modes_stay_within_the_modal_bound():
    from csph.case.modal import largest_stable_step

    sets = ["fluid.solvent_ratio=0.01",
            "fluid.modes=[{relaxation_time: 1, share: 0.5}, {relaxation_time: 0.05, share: 0.5}]"]
    for integrator in ("predictor_corrector", "extrapolated_midpoint"):
        (k_max, nu_s, elastic, relaxation), d = modal_parameters("poiseuille_oldroyd_b.yaml", sets, integrator)
        assert len(elastic) == 2
        step = min(d.dt_viscous, d.dt_relaxation, d.dt_elastic)
        assert step <= largest_stable_step(k_max, nu_s, elastic, relaxation, integrator, samples=151, iterations=30)


def test_the_derived_step_limit_of_a_viscoelastic_case_takes_the_solvent_viscosity():
    from csph.case.derived import derive
    from csph.case.loader import load_case

    # at the paper's sound speed (8 m/s) the solvent's limit binds the predictor-corrector
    case = load_case(CASES / "two_inlet.yaml", ["equation_of_state.sound_speed=8",
                                                "time.integrator=predictor_corrector"]).case
    d = derive(case)
    nu0, beta0 = case.fluid.kinematic_viscosity, case.fluid.solvent_ratio
    assert d.dt_viscous == pytest.approx(0.125 * d.h**2 / (beta0 * nu0))
    assert set(d.limits) == {"acoustic", "viscous", "force", "relaxation", "elastic"}
    assert d.dt_binding == "viscous" and d.dt_elastic > 10 * d.dt_viscous
    # 0.45 s in 25,563 steps; with the total viscosity nu0 it would take 85,208
    assert d.estimated_steps == 25563
    # the engine takes the same limits
    from csph.engine.options import options_from_case

    o = options_from_case(case)
    assert o.viscous_limit == d.dt_viscous and o.elastic_limit == d.dt_elastic
    # a Newtonian fluid has no elastic limit and keeps nu0
    newtonian = load_case(CASES / "two_inlet_newtonian.yaml", []).case
    dn = derive(newtonian)
    assert dn.dt_elastic is None and dn.dt_viscous == pytest.approx(0.125 * dn.h**2 / newtonian.fluid.kinematic_viscosity)


def test_a_fixed_step_above_the_viscoelastic_limits_names_each():
    from csph.case.checks import check_case
    from csph.case.loader import load_case

    errors = check_case(load_case(CASES / "poiseuille_xpp.yaml", ["time.step=1.0"]))[0]
    assert len(errors) == 1
    assert "viscous 0.125 h^2/(beta0 nu0) = 0.002344 s" in errors[0]
    assert "relaxation = 0.0075 s" in errors[0] and "elastic = 0.02058 s" in errors[0]
