"""Physics validation against analytic and experimental references (docs/validation.md).

Coarse versions run in CI; full resolutions are marked slow (`pytest -m slow`).
"""

import functools
from pathlib import Path

import numpy as np
import pytest

from csph.analysis.references import (
    cylinder_array_darcy_velocity,
    fitted_time_origin,
    spin_down_velocity,
    surge_front,
    surge_front_data,
    taylor_green_decay_rate,
)
from csph.case.loader import load_case
from csph.io.diagnostics import measure
from tests.helpers import CASES, poiseuille_error, sim_of

# --- hydrostatic tank ------------------------------------------------------------------------

def hydrostatic_pressure(depth, g, rho0, c):
    """The weakly compressible column's pressure at `depth` under a free surface, for the linear equation of
    state p = c^2 (rho - rho0): dp/d(depth) = rho g gives rho = rho0 exp(g depth / c^2). It exceeds the
    incompressible rho0 g depth by the fraction g depth / (2 c^2), 0.6 % at the bottom of the 0.5 m tank
    at c = 20 m/s: the model's compressibility, which a faster sound speed shrinks, not a discretisation error."""
    return rho0 * c * c * np.expm1(g * depth / (c * c))


@pytest.mark.parametrize("spacing,everywhere,below_surface_layer", [
    # measured at 10 s with the paper's walls, as fractions of rho0 g H: 12 rows of 0.04 m, 1.14 % (the top
    # row; SPH's first-order error where the kernel is cut by the free surface, which halves with d0) and
    # 0.26 % more than 2h below the surface; 25 rows of 0.02 m, 0.61 % and 0.47 %
    pytest.param(0.04, 0.013, 0.0035, id="coarse"),
    pytest.param(0.02, 0.007, 0.0055, id="fine", marks=pytest.mark.slow),
])
def test_hydrostatic_tank_stays_at_rest(spacing, everywhere, below_surface_layer):
    sim = sim_of("hydrostatic.yaml", f"particles.spacing={spacing}")
    fluid = sim.state.kind == 0
    # the column's depth is that of the lattice's rows (12 rows of 0.04 m fill 0.48 m of the 0.5 m block)
    H0 = sim.state.position[fluid, 1].max() + 0.5 * spacing
    sim.advance_to(10.0)
    s = sim.state
    fluid = s.kind == 0  # rows may be reordered as the run rebuilds its neighbours
    g, rho0, c, h = 9.81, 1000.0, 20.0, 1.5 * spacing
    assert np.abs(s.velocity[fluid]).max() < 1e-3 * np.sqrt(g * H0)
    # the column keeps its mass; its free surface stays within a spacing of where it started
    assert abs(s.position[fluid, 1].max() + 0.5 * spacing - H0) < spacing
    height = s.position[fluid, 1]
    error = np.abs(s.pressure[fluid] - hydrostatic_pressure(H0 - height, g, rho0, c)) / (rho0 * g * H0)
    assert error.max() < everywhere
    assert error[height < H0 - 2 * h].max() < below_surface_layer


# --- start-up Poiseuille (Morris, Fox & Zhu 1997) --------------------------------------------

def test_poiseuille_40_across_within_1_percent():
    # measured (h = 1.5 d0): 1.21 % at 10 across, 1.20 % at 20, 0.745 % at 40, 0.443 % at 80
    assert poiseuille_error(10) < 0.013
    assert poiseuille_error(40) < 0.01


def test_poiseuille_with_the_split_viscosity_is_as_accurate_as_morris():
    """viscous_form: split adds the stress form of div(eta L^T) to Morris's Laplacian. In a channel flow
    u(y) that term vanishes (L^T's divergence is the gradient of div u), so split keeps Morris's 1.2 %
    where the stress form, whose nested first derivatives let the layers' velocities alternate, is 58 %
    off at 10 across and 27 % at 20 (measured by poiseuille_error(n, "scheme.viscous_form=stress"))."""
    assert poiseuille_error(10, "scheme.viscous_form=split") < 0.013


@pytest.mark.slow
def test_poiseuille_converges_under_refinement():
    """The error falls at each doubling from 20 to 80 across (measured orders 0.69 and 0.75: the
    near-wall layer, whose ghost velocity is a Shepard average of the fluid, dominates)."""
    errors = [poiseuille_error(n) for n in (20, 40, 80)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 0.5), (errors, orders)


# --- Taylor-Green vortex ---------------------------------------------------------------------

@functools.lru_cache(maxsize=None)  # the coarse rate is shared by two tests
def taylor_green_rate(spacing, *overrides):
    sim = sim_of("taylor_green.yaml", f"particles.spacing={spacing}", *overrides)
    times, energy = [], []
    for k in range(6):
        if k:
            sim.advance_to(0.1 * k)
        times.append(sim.time)
        energy.append(measure(sim.state, 1000.0)["kinetic_energy"])
    # kinetic energy decays at twice the velocity's rate
    return -np.polyfit(times, np.log(energy), 1)[0] / 2


@pytest.mark.parametrize("spacing", [
    # measured: +1.51 % at 25 x 25 particles, -1.60 % at 50 x 50, -1.25 % at 80 x 80 (CI), -1.19 % at 100 x 100
    pytest.param(0.0125, id="coarse"),
    pytest.param(0.01, id="fine", marks=pytest.mark.slow),
])
def test_taylor_green_decay_rate_within_2_percent(spacing):
    rate = taylor_green_rate(spacing)
    exact = taylor_green_decay_rate(0.01, 1.0)
    assert abs(rate - exact) < 0.02 * exact


def test_taylor_green_with_the_shifted_fields_corrected_decays_at_the_same_rate():
    """With particle_shifting.correct_fields the shifted particles take their velocity from their neighbours
    (a first-order Taylor increment): the decay rate stays within 2 % (measured -1.47 % at 80 x 80 against
    -1.25 % without; -1.86 % against -1.60 % at 50 x 50), and the run differs from the uncorrected one."""
    exact = taylor_green_decay_rate(0.01, 1.0)
    rate = taylor_green_rate(0.0125, "scheme.particle_shifting.correct_fields=true")
    assert abs(rate - exact) < 0.02 * exact
    assert rate != taylor_green_rate(0.0125)


# --- dam break (Martin & Moyce 1952) ---------------------------------------------------------

def dam_break_errors(n_across, *overrides, sims=None):
    """The front's relative error at Martin & Moyce's points T < 3; the run is appended to `sims` if given."""
    a = 0.05715
    sim = sim_of("dam_break.yaml", f"particles.spacing={a / n_across!r}", *overrides)
    if sims is not None:
        sims.append(sim)
    data = surge_front_data()["MM_a2.25in"]
    scale = np.sqrt(2 * 9.81 / a)
    errors = []
    for T, Z in data[data[:, 0] < 3]:
        sim.advance_to(T / scale)
        errors.append((surge_front(sim.state.position, sim.state.kind, a / n_across) / a - Z) / Z)
    return np.asarray(errors)


def test_dam_break_front_coarse():
    errors = dam_break_errors(20)
    # measured at a/20: +8 to +15 % (the front leads Martin & Moyce's points); the 5 % target is not met
    assert np.abs(errors).max() < 0.2, errors
    assert np.all(errors > -0.05), errors


def test_the_extrapolated_midpoint_gives_the_predictor_correctors_answers_with_fewer_evaluations():
    """time.integrator: extrapolated_midpoint against the default on two references. The dam break is set by
    the acoustic limit: the same steps with one evaluation each (measured at a/20: the front's errors agree
    to 5e-6, with 3,108 evaluations against 6,215). Poiseuille is set by the viscous limit, a third of the
    predictor-corrector's: three times the steps (measured at 20 across: 1.195 % both, 4,268 evaluations
    against 2,847)."""
    sims = []
    em = "time.integrator=extrapolated_midpoint"
    front, front_em = dam_break_errors(20, sims=sims), dam_break_errors(20, em, sims=sims)
    channel, channel_em = poiseuille_error(20, sims=sims), poiseuille_error(20, em, sims=sims)
    dam, dam_em, pipe, pipe_em = sims
    assert np.abs(front_em - front).max() < 1e-3, (front, front_em)
    assert dam_em.step_count == dam.step_count
    assert dam_em.system.evaluations <= 0.51 * dam.system.evaluations
    assert abs(channel_em - channel) < 0.05 * channel and channel_em < 0.015, (channel, channel_em)
    assert pipe_em.step_count > 2.9 * pipe.step_count
    assert pipe_em.system.evaluations < 1.6 * pipe.system.evaluations


def dam_break_time_origin_fit(n_across):
    """(shift, errors): the shift dT of the experiment's time origin that brings the simulated front
    closest to Martin & Moyce's points at T < 3 (Z_sim(T - dT) against Z(T)), and the relative errors
    left with it."""
    a = 0.05715
    sim = sim_of("dam_break.yaml", f"particles.spacing={a / n_across!r}")
    scale = np.sqrt(2 * 9.81 / a)
    curve = []
    for T in np.arange(0.05, 3.01, 0.05):
        sim.advance_to(T / scale)
        curve.append((T, surge_front(sim.state.position, sim.state.kind, a / n_across) / a))
    curve = np.asarray(curve)
    data = surge_front_data()["MM_a2.25in"]
    _, shift, errors = fitted_time_origin(curve, data[data[:, 0] < 3], np.arange(0.0, 0.4001, 0.005))
    return shift, errors


def test_dam_break_front_is_the_experiment_with_a_later_time_origin():
    # measured: the front's lead over Martin & Moyce is a constant shift of time, not a wrong speed: with the
    # experiment's time origin moved by dT = 0.205 (a/20), 0.245 (a/40), 0.260 (a/80), i.e. 11 to 14 ms, every
    # point at T < 3 is within 1.5 %, 1.6 %, 1.0 %. The a/20 run here asserts 2.5 % and the shift's range.
    shift, errors = dam_break_time_origin_fit(20)
    assert np.abs(errors).max() < 0.025, (shift, errors)
    assert 0.15 < shift < 0.3, shift


@pytest.mark.slow
def test_dam_break_front_at_a_40_is_the_experiment_with_a_later_time_origin():
    # The unshifted front leads Martin & Moyce by 9 to 17 % at T < 3 (docs/validation.md); the comparison is made
    # with a fitted time origin. Measured at a/40 (40 s on 1 thread): best dT = 0.245, every point at T < 3 within
    # 1.64 % (errors -1.37, +1.64, -0.51, -1.61 %), by
    #   NUMBA_NUM_THREADS=1 python -c "from tests.test_validation import dam_break_time_origin_fit as f; print(f(40))"
    # It asserts 2 % and the shift's range.
    shift, errors = dam_break_time_origin_fit(40)
    assert np.abs(errors).max() < 0.02, (shift, errors)
    assert 0.2 < shift < 0.3, shift


# --- Oldroyd-B start-up Poiseuille (Waters & King 1970) ----------------------------------------

def oldroyd_b_poiseuille_error(n_across, beta0, elasticity, gradient="tsph"):
    """Worst |u - u_exact| / u_max over 20 times spanning the transient (first overshoot included)."""
    from csph.analysis.references import oldroyd_b_poiseuille_startup

    L, nu, F = 1e-3, 1e-6, 2e-4
    lam = elasticity * L**2 / nu
    d0 = L / n_across
    sim = sim_of("poiseuille_oldroyd_b.yaml", f"particles.spacing={d0}", f"domain.max=[{12 * d0!r}, {L!r}]",
                 f"fluid_blocks.0.max=[{12 * d0!r}, {L!r}]", f"fluid.solvent_ratio={beta0}",
                 f"fluid.modes.0.relaxation_time={lam}", f"scheme.gradient={gradient}")
    umax = F * L**2 / (8 * nu)
    t_end = max(1.0, 4 * lam)
    worst = 0.0
    for t in np.linspace(t_end / 20, t_end, 20):
        sim.advance_to(t)
        fluid = sim.state.kind == 0
        y = sim.state.position[fluid, 1]
        u = sim.state.velocity[fluid, 0]
        worst = max(worst, np.abs(u - oldroyd_b_poiseuille_startup(y, t, L, nu, beta0, lam, F)).max() / umax)
    return worst


@pytest.mark.parametrize("beta0,elasticity,gradient", [
    # measured at 20 across: 1.15 % (TSPH), 1.11 % (CSPH); 0.92 % (CSPH)
    (0.3, 0.1, "tsph"), (0.3, 0.1, "csph"), (0.5, 0.5, "csph"),
])
def test_oldroyd_b_poiseuille_coarse(beta0, elasticity, gradient):
    assert oldroyd_b_poiseuille_error(20, beta0, elasticity, gradient) < 0.02


@pytest.mark.slow
@pytest.mark.parametrize("beta0,elasticity,gradient", [
    # measured at 40 across: CSPH 0.36 %, 0.70 %, 0.69 %; TSPH 0.84 %, 1.02 % (TSPH at beta0 0.1, E 0.5: the
    # next test)
    (0.3, 0.1, "csph"), (0.1, 0.02, "csph"), (0.1, 0.5, "csph"),
    (0.3, 0.1, "tsph"), (0.1, 0.02, "tsph"),
])
def test_oldroyd_b_poiseuille_within_2_percent(beta0, elasticity, gradient):
    assert oldroyd_b_poiseuille_error(40, beta0, elasticity, gradient) < 0.02


@pytest.mark.slow
def test_oldroyd_b_poiseuille_tsph_at_high_elasticity_within_3_percent():
    """TSPH at beta0 0.1, E 0.5 (the centre velocity overshoots to 2.2 u_max), 40 across: measured 2.51 % of
    u_max, so plain SPH misses the 2 % target on this flow at this resolution, which CSPH meets (0.69 %, the
    test above). It asserts 3 %, a bound the measured level meets with margin, so that a change that makes
    TSPH worse here fails it. Measured (8 s on one thread once compiled; -s prints the figure) by
      NUMBA_NUM_THREADS=1 pytest -m slow -n 0 -s -k tsph_at_high_elasticity tests/test_validation.py
    """
    error = oldroyd_b_poiseuille_error(40, 0.1, 0.5, "tsph")
    print(f"Oldroyd-B start-up Poiseuille, TSPH, beta0 0.1, E 0.5, 40 across: {error:.2%} of u_max")
    assert error < 0.03, error


# --- elliptical drop (Monaghan 1994) ---------------------------------------------------------

def drop_errors(case_file, spacing, gradient, *overrides):
    """(relative errors of the semi-axes against the ellipsoid ODE at the case's end time, surface roughness)."""
    from csph.analysis.references import drop_surface_roughness
    from csph.analysis.study_references import drop_axis_errors

    sim = sim_of(case_file, f"particles.spacing={spacing}", f"scheme.gradient={gradient}", *overrides)
    errors = drop_axis_errors(sim)
    fluid = sim.state.kind == 0
    roughness = drop_surface_roughness(sim.state.position[fluid], sim.state.mass[fluid], spacing)
    return errors, roughness


@pytest.mark.parametrize("spacing,gradient,major_error", [
    # measured semi-major / semi-minor axis errors: TSPH 40 across +0.92 % / +10.6 %; CSPH 20 across -0.15 % / -1.1 %
    (0.025, "tsph", 0.01), (0.05, "csph", 0.01),
])
def test_2d_drop_semi_major_axis_within_1_percent(spacing, gradient, major_error):
    errors, roughness = drop_errors("drop_2d.yaml", spacing, gradient)
    print(f"2D drop, d0 = {spacing}, {gradient}: axis errors {errors}, surface roughness {roughness:.3f} d0")
    assert abs(errors[1]) < major_error
    if gradient == "csph":
        assert abs(errors[0]) < 0.02  # the minor axis too, which TSPH misses by 10 %


@pytest.mark.parametrize("gradient,shifting", [
    # measured at d0 = 0.05 (10 across the radius, 4224 particles), major / minor axis:
    # TSPH +1.09 % / +24 %; CSPH with Fickian shifting +0.80 % / +2.9 % (TSPH with shifting +0.84 % / +3.2 %)
    ("tsph", "none"), ("csph", "fickian"),
])
def test_3d_stretching_drop_semi_major_axis_within_2_percent(gradient, shifting):
    errors, roughness = drop_errors("drop_stretch.yaml", 0.05, gradient, f"scheme.particle_shifting.form={shifting}")
    print(f"3D drop, {gradient}, shifting {shifting}: axis errors {errors}, surface roughness {roughness:.3f} d0")
    assert abs(errors[2]) < 0.02


@pytest.mark.slow
def test_3d_stretching_drop_csph_without_shifting_is_stopped_by_the_density_guard():
    """The 3D CSPH drop without particle shifting is unstable at d0 = 0.05 (with shifting it is stable): the
    blow-up guard stops it on the density error. Measured: step 447, t = 0.00481 s, density error 0.173 against
    guard.density_error = 0.1, 8 particles named (15 s on 1 thread)."""
    from csph.engine.guard import BlowUp

    with pytest.raises(BlowUp) as info:
        drop_errors("drop_stretch.yaml", 0.05, "csph")
    stop = info.value
    assert stop.check == "density-error", str(stop)
    assert "blow-up guard: the density error reached" in str(stop) and "guard.density_error = 0.1" in str(stop)
    assert 0.003 < stop.time < 0.007 and stop.particle_ids, (stop.time, stop.particle_ids)


# --- XPP start-up channel flow against an independent 1D solve --------------------------------

def channel_startup_error(n, times, sets=(), rate=None):
    """Worst |u - u_ref| / max |u_ref| of the shipped XPP channel (plain SPH, linear EOS, 12 spacings long) at
    n particles across, with the overrides `sets`, at `times`, against a 1D finite-difference solve of the
    same fluid (tests/channel_reference.py; `rate` the model's law, XPP when None); and the reference."""
    from csph.case.derived import mode_parameters
    from tests.channel_reference import channel_startup

    L, nu, F, beta = 1e-3, 1e-6, 2e-2, 0.3
    d0 = L / n
    sim = sim_of("poiseuille_xpp.yaml", f"particles.spacing={d0}", f"domain.max=[{12 * d0!r}, {L!r}]",
                 f"fluid_blocks.0.max=[{12 * d0!r}, {L!r}]", "scheme.gradient=tsph", *sets)
    y, u_ref = channel_startup(times, L, 1000.0, beta * 1000.0 * nu, F, mode_parameters(sim.case.fluid), cells=100,
                               rate=rate, sparse=True)
    worst = 0.0
    for k, t in enumerate(times):
        sim.advance_to(t)
        fluid = sim.state.kind == 0
        ys, us = sim.state.position[fluid, 1], sim.state.velocity[fluid, 0]
        worst = max(worst, np.abs(us - np.interp(ys, y, u_ref[k])).max() / np.abs(u_ref).max())
    return worst, u_ref


def test_xpp_channel_startup_matches_a_finite_difference_solve():
    """Shear-thinning XPP start-up (Wi about 1 at the wall, centre velocity 1.35 times the Newtonian one) at 20
    particles across against a 1D finite-difference solve of the same model (tests/channel_reference.py).
    Measured: 0.94 % of the largest velocity with the linear EOS; 6.2 % with the quadratic EOS (9), whose
    pressure force does not depend on the density and so cannot balance the normal-stress gradients."""
    L, nu, F = 1e-3, 1e-6, 2e-2
    worst, u_ref = channel_startup_error(20, np.linspace(0.1, 1.0, 10))
    assert u_ref[-1].max() > 1.3 * F * L**2 / (8 * nu)  # the XPP fluid has thinned
    assert worst < 0.02, worst


def giesekus_channel_error(n, t_end, mobility=0.3):
    """Worst |u - u_ref| / max |u_ref| of a Giesekus start-up channel at n particles across, at 10 times up to
    t_end, against a 1D finite-difference solve of the same model (tests/channel_reference.py); and the
    reference's centre velocity at t_end over the Newtonian F L^2 / (8 nu0)."""
    from tests.channel_reference import giesekus_rate

    L, nu, F = 1e-3, 1e-6, 2e-2
    # the XPP channel with a Giesekus fluid of the same lambda and beta0
    worst, u_ref = channel_startup_error(
        n, np.linspace(t_end / 10, t_end, 10),
        ("fluid.model=giesekus", f"fluid.modes=[{{relaxation_time: 0.1, share: 1.0, mobility: {mobility}}}]"),
        rate=giesekus_rate)
    return worst, u_ref[-1].max() / (F * L**2 / (8 * nu))


def test_giesekus_channel_startup_matches_a_finite_difference_solve():
    """Giesekus start-up (alpha = 0.3, Wi about 1 at the wall) at 20 particles across to t = 0.5 s (about 1100
    steps), against a 1D finite-difference solve of the same model. The fluid has thinned: its centre velocity
    is 1.20 times the Newtonian one at 0.5 s, where Oldroyd-B's is 1.02, so a missing or wrong tau.tau term
    misses by 15 %. Measured: 0.92 % of the largest velocity (4.8 % at 10 across)."""
    worst, centre = giesekus_channel_error(20, 0.5)
    assert centre > 1.15, centre
    assert worst < 0.02, worst


@pytest.mark.slow
def test_giesekus_channel_startup_at_40_across():
    """The same at 40 across to t = 1.0 s (centre velocity 1.23 times the Newtonian one). Measured: 0.45 % of
    the largest velocity."""
    worst, centre = giesekus_channel_error(40, 1.0)
    assert centre > 1.2, centre
    assert worst < 0.01, worst


# --- spin-down in a circular container (a Bessel series) -------------------------------------

def spin_down_error(*overrides):
    """Largest |u_theta - series| / (Omega R) over t = 0.1 to 0.8 s, and the largest radial speed."""
    sim = sim_of("spin_down.yaml", *overrides)
    worst, radial = 0.0, 0.0
    for t in (0.1, 0.2, 0.4, 0.8):
        sim.advance_to(t)
        s = sim.state
        fluid = s.kind == 0
        x, u = s.position[fluid], s.velocity[fluid]
        r = np.sqrt((x**2).sum(axis=1))
        u_theta = (x[:, 0] * u[:, 1] - x[:, 1] * u[:, 0]) / np.maximum(r, 1e-12)
        u_r = (x[:, 0] * u[:, 0] + x[:, 1] * u[:, 1]) / np.maximum(r, 1e-12)
        worst = max(worst, np.abs(u_theta - spin_down_velocity(r, t, 1.0, 1.0, 0.1)).max())
        radial = max(radial, np.abs(u_r).max())
    return worst, radial


def test_spin_down_rings_against_the_bessel_series():
    # measured, ring lattice: 3.56 % at 10 rings, 1.41 % at 20, 0.90 % at 40 (largest radial speed 0.3 %)
    error, radial = spin_down_error("particles.spacing=0.1")
    assert error < 0.04 and radial < 0.005, (error, radial)


@pytest.mark.slow
def test_spin_down_rings_converge_and_beat_the_square_lattice():
    rings = [spin_down_error(f"particles.spacing={d}")[0] for d in (0.1, 0.05)]
    square = spin_down_error("particles.spacing=0.05", "fluid_blocks.0.lattice=cartesian")[0]
    assert rings[1] < 0.015 and rings[1] < 0.6 * rings[0], rings
    # the square lattice leaves a staircase gap at the wall (paper Fig. 8b): measured 24 % error at 20 across
    assert square > 5 * rings[1], (square, rings)


# --- flow through a periodic array of cylinders (Sangani & Acrivos 1982) ----------------------

def cylinder_array_darcy_errors(spacing, times, *overrides):
    """The Darcy velocity's error against Sangani & Acrivos at each of `times`, and the fluid's volume sum
    m / rho at the start and at the end."""
    sim = sim_of("cylinder_array.yaml", f"particles.spacing={spacing}", *overrides)
    exact = cylinder_array_darcy_velocity(5e-5, 1e-4, 0.1, 0.02)
    errors, volumes = [], []
    for t in (0.0,) + tuple(times):
        sim.advance_to(t)
        s = sim.state
        fluid = s.kind == 0
        volume = s.mass[fluid] / s.density[fluid]
        volumes.append(volume.sum())
        errors.append((volume * s.velocity[fluid, 0]).sum() / 0.1**2 / exact - 1.0)
    return np.array(errors[1:]), volumes[0], volumes[-1]


def test_cylinder_array_darcy_velocity_against_sangani_acrivos():
    # the mean over t = 100 to 125 s, once the particles' arrangement around the cylinder has settled;
    # measured +5.1 % at 20 across, +0.30 % at 40
    coarse, medium = (cylinder_array_darcy_errors(d, (100.0, 112.5, 125.0))[0].mean() for d in (0.005, 0.0025))
    assert abs(medium) < 0.01 and abs(medium) < 0.25 * abs(coarse), (coarse, medium)


def test_a_held_fluid_volume_keeps_the_darcy_velocity_steady():
    """At h = 1.3 d0 and 20 across, where the continuity equation lets the mean density creep fastest: with
    the volume held the Darcy velocity stays within its fluctuations from t = 100 to 500 s; left free the
    mean density rises (1.2 % by 500 s, measured) and the Darcy velocity falls from +1.8 % to -8 %."""
    times = (100.0, 450.0, 475.0, 500.0)
    held, start, end = cylinder_array_darcy_errors(0.005, times, "particles.smoothing_ratio=1.3")
    assert end == pytest.approx(start, rel=1e-5)  # to within one step's creep: the hold lags a step
    assert abs(held[1:].mean() - held[0]) < 0.02, held
    free, start, end = cylinder_array_darcy_errors(0.005, times, "particles.smoothing_ratio=1.3",
                                                   "scheme.fluid_volume=free")
    assert start / end - 1.0 > 0.005, (start, end)
    assert free[1:].mean() - free[0] < -0.05, free


# --- Oldroyd-B flow past cylinders in a channel (paper Fig. 5-7) -------------------------------

def cylinder_channel_mean_velocity(spacing, t, *overrides):
    sim = sim_of("cylinder_channel_oldroyd_b.yaml", f"particles.spacing={spacing}", *overrides)
    sim.advance_to(t)
    s = sim.state
    fluid = s.kind == 0
    return (s.mass[fluid] / s.density[fluid] * s.velocity[fluid, 0]).sum() / (0.05 * 0.08)


NEWTONIAN = ("fluid.model=newtonian", "fluid.modes=[]", "fluid.solvent_ratio=null")


def script_module(name):
    import importlib.util
    path = Path(__file__).resolve().parents[1] / "studies" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def stokes_reference():
    """studies/cylinder_stokes_reference.py: the same geometry on a staggered finite-difference grid."""
    return script_module("cylinder_stokes_reference")


def test_cylinder_channel_stokes_reference_is_second_order_on_poiseuille():
    # the reference solver itself, on the channel without its cylinder: 3.1e-4 at 10 cells across the
    # gap (80 across the channel), 7.8e-5 at 20
    reference = stokes_reference()
    coarse, fine = reference.channel_check(10), reference.channel_check(20)
    assert abs(fine) < 1e-4 and 3.5 < coarse / fine < 4.5, (coarse, fine)


def test_cylinder_channel_newtonian_flow_rate_against_finite_differences():
    # Newtonian flow at the case's force against the Stokes solve of the same geometry (Re 0.024, so the
    # inertia changes the flow rate by less than 1e-3): csph at 32 across the channel -0.4 % (+1.3 % with
    # Molteni-Colagrossi density diffusion); the reference changes by 0.05 % from 20 to 40 cells across
    # the gap.
    reference = stokes_reference()
    g, x, _, _ = reference.solve(20, 0.0)
    mean_velocity_per_force = reference.measures(g, x)["flow_rate"] / (reference.H / 2)
    force = load_case(CASES / "cylinder_channel_oldroyd_b.yaml").case.body_force[0]
    csph = cylinder_channel_mean_velocity(0.0025, 60.0, *NEWTONIAN)
    assert abs(csph / (mean_velocity_per_force * force) - 1.0) < 0.03, (csph, mean_velocity_per_force * force)


@pytest.mark.parametrize("spacing,t,tolerance", [
    # At We = 0.06 the Oldroyd-B flow rate is the Newtonian one to O(We^2): measured +12.3 % at 32 across
    # the channel (+11.4 % with Molteni-Colagrossi density diffusion; the polymer stress in the 8-particle
    # gaps beside the cylinder is under-resolved). At the paper's 71 across, t = 30 s: +1.7 % (mean velocity
    # 1.217e-4 m/s, the published U); +0.3 % at a tenth of the force (We 0.006, with Molteni-Colagrossi
    # diffusion). Without the polymer stress the flow would be 5 times faster.
    pytest.param(0.0025, 60.0, 0.13, id="coarse"),
    pytest.param(0.0011267606, 30.0, 0.02, id="paper", marks=pytest.mark.slow),
])
def test_cylinder_channel_oldroyd_b_flow_rate_at_low_weissenberg(spacing, t, tolerance):
    elastic = cylinder_channel_mean_velocity(spacing, t)
    newtonian = cylinder_channel_mean_velocity(spacing, t, *NEWTONIAN)
    assert abs(elastic / newtonian - 1.0) < tolerance, (elastic, newtonian)


@pytest.mark.slow
@pytest.mark.timeout(5400)
def test_cylinder_channel_eddy_grows_with_weissenberg():
    # The eddy in the neck between two cylinders (paper Fig. 6), 20 particles across the 10 mm gap, We 0.6
    # by the force at lambda = 10 s, against the Newtonian twin at the same force (about 25 minutes each on
    # one thread). Measured: backflow midway between the cylinders 2.5 % of the mean velocity and 6.7 % of
    # the fluid between the centres in the eddy (Oldroyd-B), against 0.98 % and 4.7 % (Newtonian at the
    # force of We 0.06) and 0.94 % and 4.6 % in the finite-difference Stokes solve.
    vortex = script_module("cylinder_vortex")
    spacing = 0.01 / 20
    elastic = vortex.run(spacing, "oldroyd_b", 0.6, 60.0, 13, 12.0, 0.25 * spacing)
    newtonian = vortex.run(spacing, "newtonian", 0.6, 60.0, 13, 12.0, 0.25 * spacing)
    reference = stokes_reference()
    g, x, _, _ = reference.solve(20, 0.0)
    stokes = reference.measures(g, x)
    assert abs(newtonian["midway_backflow"] / stokes["midway_backflow"] - 1.0) < 0.15, (newtonian, stokes)
    assert elastic["midway_backflow"] > 2.0 * newtonian["midway_backflow"], (elastic, newtonian)
    assert elastic["eddy_area_share"] > 1.25 * newtonian["eddy_area_share"], (elastic, newtonian)
