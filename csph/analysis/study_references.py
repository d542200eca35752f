"""The references `csph study` measures a variant's error against, by case name.

Each takes a fresh Simulation, advances it (to the case's end time at most) and returns the error as one
number with what it means. The same measures are asserted in tests/test_validation.py.
"""

from __future__ import annotations

import numpy as np

from csph.analysis.references import (
    cylinder_array_darcy_velocity,
    drop_semi_axes,
    ellipsoid_drop,
    oldroyd_b_poiseuille_startup,
    poiseuille_startup,
    spin_down_velocity,
    surge_front,
    surge_front_data,
    taylor_green_decay_rate,
)
from csph.errors import CsphError
from csph.io.diagnostics import measure
from csph.sph.kinds import FLUID


def _channel(sim):
    c = sim.case
    height = c.domain.max[1] - c.domain.min[1]
    return height, c.fluid.kinematic_viscosity, c.body_force[0]


def _times(times) -> str:
    """The times a measure was taken at, as its label states them: "t = 0.1, 0.2 s"."""
    shown = list(dict.fromkeys(f"{t:.4g}" for t in times))  # a run stopped short reaches one time only once
    return "t = " + ", ".join(shown) + " s"


def _span(times) -> str:
    """The span a measure was taken over, as its label states it: "t = 0 to 0.5 s" (one time: "t = 0.5 s")."""
    first, last = f"{times[0]:.4g}", f"{times[-1]:.4g}"
    return f"t = {first} s" if first == last else f"t = {first} to {last} s"


def poiseuille_newtonian(sim):
    L, nu, F = _channel(sim)
    umax = F * L**2 / (8 * nu)
    worst = 0.0
    measured = []  # the times reached (time.max_steps may stop the run short of one)
    for t in [t for t in (0.0225, 0.1125, 1.0) if t <= sim.case.time.end] or [sim.case.time.end]:
        sim.advance_to(t)
        measured.append(sim.time)
        fluid = sim.state.kind[: sim.state.n_owned] == FLUID
        y, u = sim.state.position[fluid, 1], sim.state.velocity[fluid, 0]
        worst = max(worst, float(np.abs(u - poiseuille_startup(y, t, L, nu, F)).max() / umax))
    return worst, f"largest |u - u_exact| / u_max of start-up Poiseuille flow at {_times(measured)}"


def poiseuille_oldroyd_b(sim):
    L, nu, F = _channel(sim)
    fluid_model = sim.case.fluid
    beta0 = fluid_model.solvent_ratio
    lam = fluid_model.modes[0].relaxation_time
    umax = F * L**2 / (8 * nu)
    worst = 0.0
    for t in np.linspace(sim.case.time.end / 20, sim.case.time.end, 20):
        sim.advance_to(t)
        fluid = sim.state.kind[: sim.state.n_owned] == FLUID
        y, u = sim.state.position[fluid, 1], sim.state.velocity[fluid, 0]
        exact = oldroyd_b_poiseuille_startup(y, t, L, nu, beta0, lam, F, density=fluid_model.density)
        worst = max(worst, float(np.abs(u - exact).max() / umax))
    return worst, "largest |u - u_exact| / u_max of start-up Oldroyd-B Poiseuille flow over 20 times"


def taylor_green(sim):
    """The decay rate of the kinetic energy over t = 0 to 0.5 s, or to the end time when that is sooner;
    the label states the span measured."""
    end = min(0.5, sim.case.time.end)
    times, energy = [], []
    for t in np.linspace(0.0, end, 6):
        if t > 0:
            sim.advance_to(t)
        times.append(sim.time)
        energy.append(measure(sim.state, sim.options.rest_density)["kinetic_energy"])
    rate = -np.polyfit(times, np.log(energy), 1)[0] / 2  # the energy decays at twice the velocity's rate
    length = sim.case.domain.max[0] - sim.case.domain.min[0]
    exact = taylor_green_decay_rate(sim.case.fluid.kinematic_viscosity, length)
    return abs(rate - exact) / exact, f"|decay rate - exact| / exact of the Taylor-Green vortex over {_span(times)}"


def drop_axis_errors(sim) -> np.ndarray:
    """Relative errors of the drop's semi-axes at the case's end time against the ellipsoid ODE, which
    starts from the lattice drop's own second-moment axes (0.3 % off the nominal radius at 20 across)."""
    block = sim.case.fluid_blocks[0]
    rates = np.diag(np.asarray(block.velocity.gradient))
    fluid = sim.state.kind == FLUID
    start = drop_semi_axes(sim.state.position[fluid], sim.state.mass[fluid])
    sim.advance_to(sim.case.time.end)
    fluid = sim.state.kind == FLUID
    got = drop_semi_axes(sim.state.position[fluid], sim.state.mass[fluid])
    want = ellipsoid_drop(start, rates, sim.case.time.end)
    return (got - want) / want


def elliptical_drop(sim):
    return float(np.abs(drop_axis_errors(sim)).max()), "largest relative error of the drop's semi-axes at the end time"


def dam_break(sim):
    a = sim.case.fluid_blocks[0].max[0] - sim.case.fluid_blocks[0].min[0]
    data = surge_front_data()["MM_a2.25in"]
    scale = np.sqrt(2 * abs(sim.case.body_force[-1]) / a)
    worst = 0.0
    points = data[data[:, 0] < 3]
    measured = []  # the dimensionless times T reached
    for T, Z in points:
        if T / scale > sim.case.time.end:
            break
        sim.advance_to(T / scale)
        measured.append(sim.time * scale)
        front = surge_front(sim.state.position, sim.state.kind, sim.case.particles.spacing) / a
        worst = max(worst, abs(front - Z) / Z)
    if len(measured) == len(points) and np.isclose(measured[-1], points[-1, 0]):
        span = "for T < 3"
    elif measured:
        span = f"for T <= {measured[-1]:.3g} (the points the run reached of those for T < 3)"
    else:
        span = "at no point: the run ends before the first one"
    return worst, f"largest |front - Martin & Moyce| / Martin & Moyce (a = 2.25 in) {span}"


def spin_down(sim):
    """The azimuthal velocity of fluid spun down by a resting circular wall, against the Bessel series,
    at t = 0.1, 0.2, 0.4 and 0.8 s, those up to the end time (the same measure as tests/test_validation.py)."""
    wall = next(w for w in sim.case.walls if w.type == "cylinder")
    radius, centre = wall.radius, np.asarray(wall.centre, dtype=float)
    omega = sim.case.fluid_blocks[0].velocity.angular_velocity
    nu = sim.case.fluid.kinematic_viscosity
    worst = 0.0
    measured = []
    for t in [t for t in (0.1, 0.2, 0.4, 0.8) if t <= sim.case.time.end] or [sim.case.time.end]:
        sim.advance_to(t)
        measured.append(sim.time)
        fluid = sim.state.kind[: sim.state.n_owned] == FLUID
        x = sim.state.position[fluid] - centre
        u = sim.state.velocity[fluid]
        r = np.sqrt((x**2).sum(axis=1))
        u_theta = (x[:, 0] * u[:, 1] - x[:, 1] * u[:, 0]) / np.maximum(r, 1e-12)
        worst = max(worst, float(np.abs(u_theta - spin_down_velocity(r, t, omega, radius, nu)).max()))
    return worst / (omega * radius), f"largest |u_theta - Bessel series| / (Omega R) over {_span(measured)}"


def _mean_velocity(sim, area: float) -> float:
    """The fluid's volume flux along x over `area`: its mean velocity over the whole cell."""
    s, n = sim.state, sim.state.n_owned
    fluid = s.kind[:n] == FLUID
    return float((s.mass[:n][fluid] / s.density[:n][fluid] * s.velocity[:n][fluid, 0]).sum() / area)


def cylinder_array(sim):
    """The Darcy velocity of the periodic square array of cylinders at the end time against Sangani &
    Acrivos (1982)."""
    c = sim.case
    wall = next(w for w in c.walls if w.type == "cylinder")
    period = c.domain.max[0] - c.domain.min[0]
    sim.advance_to(c.time.end)
    exact = cylinder_array_darcy_velocity(c.body_force[0], c.fluid.kinematic_viscosity, period, wall.radius)
    return (abs(_mean_velocity(sim, period**2) / exact - 1.0),
            "|Darcy velocity / Sangani & Acrivos - 1| at the end time")


# the Stokes flow of the cylinder channel (Lr = 2.5: a 0.05 m cell of a 0.08 m channel, r_c = 0.02 m) by
# studies/cylinder_stokes_reference.py: mean velocity per unit body force at nu = 1e-4 m^2/s, 20 and 40
# cells across the gap agreeing to 0.05 % [m/s per m/s^2]
CYLINDER_CHANNEL_MEAN_VELOCITY_PER_FORCE = 0.2439
CYLINDER_CHANNEL_GEOMETRY = (0.05, 0.08, 0.02, 1e-4)


def cylinder_channel(sim):
    """The mean velocity of the cylinder channel at the end time against the finite-difference Stokes
    solve of the geometry; at the case's We 0.06 an Oldroyd-B fluid differs from it by O(We^2), 0.4 %."""
    c = sim.case
    wall = next(w for w in c.walls if w.type == "cylinder")
    length, height = c.domain.max[0] - c.domain.min[0], c.domain.max[1] - c.domain.min[1]
    geometry = (length, height, wall.radius, c.fluid.kinematic_viscosity)
    if not np.allclose(geometry, CYLINDER_CHANNEL_GEOMETRY, rtol=1e-9):
        raise CsphError(f"study: the cylinder channel's reference holds for (cell, height, radius, nu) = "
                         f"{CYLINDER_CHANNEL_GEOMETRY}, not {geometry}; run studies/cylinder_stokes_reference.py "
                         f"for another geometry")
    sim.advance_to(c.time.end)
    exact = CYLINDER_CHANNEL_MEAN_VELOCITY_PER_FORCE * c.body_force[0]
    return (abs(_mean_velocity(sim, length * height) / exact - 1.0),
            "|mean velocity / finite-difference Stokes - 1| at the end time")


REFERENCES = {
    "poiseuille_newtonian": poiseuille_newtonian,
    "poiseuille_oldroyd_b": poiseuille_oldroyd_b,
    "taylor_green": taylor_green,
    "drop_2d": elliptical_drop,
    "drop_stretch": elliptical_drop,
    "dam_break": dam_break,
    "spin_down": spin_down,
    "cylinder_array": cylinder_array,
    "cylinder_channel_oldroyd_b": cylinder_channel,
}
