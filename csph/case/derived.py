"""Numbers that follow from a validated case: resolution, time-step and relaxation limits, Re and Mach,
particle counts (estimated, and by kind of a built scene or state), memory per particle and the
polymer modes' parameter rows. numpy and the standard library only: `csph validate`, the scene builder,
the engine and io share these formulas without importing numba.

Time-step limits (paper eq. 34), with h = smoothing_ratio * spacing, c the sound speed,
nu the kinematic viscosity and g = |body_force|:

    acoustic  dt_a = acoustic_factor * h / c
    viscous   dt_v = viscous_factor * h^2 / nu_s       (nu_s: nu0 Newtonian, the solvent's beta0 nu0 viscoelastic)
    force     dt_f = force_factor * sqrt(h / g)        (only when g > 0)
    relaxation dt_r = 0.25 * min(lambda0s)             (viscoelastic; each mode's fastest time, lambda0s = r lambda0b for XPP)
    elastic   dt_e                                     (viscoelastic; the polymer's elastic wave, below)

With `time.integrator: extrapolated_midpoint` the limits set by damped modes (viscous, and the
relaxation limit of a polymer) are a third of these: its stability bound on the negative real axis,
dt |lambda| <= 2/3, against the predictor-corrector's 2, which the factors were set for.

The polymer stress is integrated explicitly, so of the zero-shear viscosity only the solvent's part
diffuses the velocity; the polymer's part is a relaxation (dt_r) and an elastic shear wave of speed
c_e = sqrt(sum G0 / rho0). With K = 2 / (viscous_factor h^2), the largest eigenvalue of the discrete
Laplacian in the viscous limit's calibration, and lambda_max the slowest mode's relaxation time:

    predictor-corrector    dt_e = (4 (nu_s K + 1 / lambda_max) / (c_e^4 K^2))^(1/3)
    extrapolated midpoint  dt_e = 0.7 / (c_e sqrt(K))  (= 0.175 h / c_e at viscous_factor 0.125)

The predictor-corrector damps no undamped oscillation (|1 + z + z^2/2| > 1 on the imaginary axis), so
its elastic limit is where the solvent's and the relaxation's damping outweigh that growth; the
extrapolated midpoint damps up to dt omega = 0.77 on the imaginary axis. With dt_v and dt_r these keep
the coupled modal problem stable (csph.case.modal; docs/stability.md); at the shipped cases' beta0 the
solvent limit binds.

With `time.viscosity: implicit` the solvent's viscous term is solved for the new velocity each step
(csph.engine.viscous_solve), so dt_v does not apply; it is still computed, to show what the solve
removes. The elastic limit is then the modal problem's bound for the implicit-explicit step (the
implicit solvent damps the elastic wave), found by bisection.

A fixed `time.step` must not exceed the smallest of them. The adaptive step
uses the same limits with the acoustic one taken at the current maximum speed,
h / (c + max|u|); its first value is estimated here with max|u| = U, the
reference velocity.

Reference scales, when `reference` does not give them:

- velocity U: the largest of the initial speed (the maximum of |u| over each
  block: |value| for a uniform field, the corners of the block for a linear
  one, the amplitude for Taylor-Green) and the free-fall speed sqrt(2 g H),
  with H the tallest extent of a fluid block along the body force;
- length L: the smallest extent of the largest fluid block (by volume), which
  is the channel width of a channel, the column width of a dam break and the
  period of a Taylor-Green box.

Re = U L / nu and Mach = U / c.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass

import numpy as np

from csph.case.modal import largest_stable_step
from csph.case.schema import (
    Case,
    FluidBlock,
    Inlet,
    LinearVelocity,
    RotationVelocity,
    TaylorGreenVelocity,
    UniformVelocity,
)
from csph.physics.models import model_of
from csph.sph.kinds import FLUID, RESERVE, WALL

__all__ = ["Derived", "derive", "block_max_speed", "reference_velocity", "reference_length", "lattice_count",
           "acoustic_limit", "viscous_limit", "force_limit", "relaxation_limit", "damped_limit_scale",
           "solvent_kinematic_viscosity", "elastic_limit", "ELASTIC_EXTRAPOLATED_BOUND",
           "counts_by_kind", "estimated_particles", "bytes_per_particle", "mode_parameters"]

# state, work arrays and neighbour list per particle of a Newtonian run in 3D float64 with h = 1.3 d0, as
# measured by `csph bench` (765 bytes); bytes_per_particle adds the viscoelastic and corrected-gradient arrays
BYTES_PER_PARTICLE = 765
# the same with scheme.precision: float32, measured by `csph bench --precision float32`
BYTES_PER_PARTICLE_FLOAT32 = 645

# the extrapolated midpoint (time.integrator) is stable on the negative real axis for dt |lambda| <= 2/3: its
# amplification matrix has the eigenvalue -1 there (tests/test_engine.py); the predictor-corrector's bound is 2
EXTRAPOLATED_REAL_AXIS_BOUND = 2.0 / 3.0


def damped_limit_scale(integrator: str) -> float:
    """Scale of the viscous and relaxation limits for `integrator` (time.integrator), relative to the
    predictor-corrector's."""
    return EXTRAPOLATED_REAL_AXIS_BOUND / 2.0 if integrator == "extrapolated_midpoint" else 1.0


def acoustic_limit(acoustic_factor: float, h: float, sound_speed: float, speed: float = 0.0) -> float:
    """acoustic_factor h / (c + speed) [s]; speed 0 gives the limit known before the run, the engine passes
    the measured maximum speed."""
    return acoustic_factor * h / (sound_speed + speed)


def viscous_limit(viscous_factor: float, h: float, kinematic_viscosity: float, integrator: str) -> float:
    """viscous_factor h^2 / nu [s], scaled by damped_limit_scale(integrator); no limit (infinity) without a
    viscosity to diffuse the velocity (a viscoelastic fluid without solvent, beta0 = 0)."""
    if kinematic_viscosity <= 0.0:
        return math.inf
    return damped_limit_scale(integrator) * viscous_factor * h**2 / kinematic_viscosity


def force_limit(force_factor: float, h: float, acceleration: float) -> float:
    """force_factor sqrt(h / a) [s] for an acceleration a > 0 (|g| before the run, the measured maximum in it)."""
    return force_factor * math.sqrt(h / acceleration)


def relaxation_limit(fluid, integrator: str) -> float | None:
    """0.25 of the shortest polymer relaxation time (each model's fastest_relaxation of a mode: lambda0s =
    r lambda0b for XPP, lambda for Oldroyd-B and Giesekus), scaled by damped_limit_scale(integrator); None
    for a Newtonian fluid. The stress update is explicit, so a step must resolve the fastest relaxation."""
    if fluid.model == "newtonian" or not fluid.modes:
        return None
    model = model_of(fluid)
    times = [model.fastest_relaxation(row) for row in model.parameter_rows(fluid)]
    return 0.25 * damped_limit_scale(integrator) * min(times)


# the extrapolated midpoint's elastic-wave bound dt omega_max <= 0.7, omega_max = c_e sqrt(K): below its
# imaginary-axis bound 0.77, and stable on the modal problem with the viscous and relaxation limits
# (tests/test_stability.py)
ELASTIC_EXTRAPOLATED_BOUND = 0.7


def solvent_kinematic_viscosity(fluid) -> float:
    """The part of the viscosity that diffuses the velocity [m^2/s]: nu0 for a Newtonian fluid, the solvent's
    beta0 nu0 for a viscoelastic one (its polymer part is the explicit stress)."""
    if fluid.model == "newtonian" or not fluid.modes:
        return fluid.kinematic_viscosity
    return fluid.solvent_ratio * fluid.kinematic_viscosity


def elastic_limit(fluid, viscous_factor: float, h: float, integrator: str,
                  implicit_solvent: bool = False) -> float | None:
    """The polymer's elastic-wave limit dt_e [s] of the module docstring; None for a Newtonian fluid. With
    `implicit_solvent` (time.viscosity: implicit) it is the modal problem's bound for the implicit-explicit
    step (csph.case.modal, found by bisection): the implicit solvent damps the wave, so the bound lies far
    above the explicit one whenever the solvent viscosity is not small."""
    if fluid.model == "newtonian" or not fluid.modes:
        return None
    rows = model_of(fluid).parameter_rows(fluid)
    c2 = sum(row[0] for row in rows) / fluid.density  # c_e^2 = sum G0 / rho0
    if c2 <= 0.0:
        return None
    k = 2.0 / (viscous_factor * h**2)
    if implicit_solvent:
        return _implicit_elastic_limit(k, solvent_kinematic_viscosity(fluid),
                                       tuple(row[0] / fluid.density for row in rows), tuple(row[1] for row in rows),
                                       integrator)
    if integrator == "extrapolated_midpoint":
        return ELASTIC_EXTRAPOLATED_BOUND / math.sqrt(c2 * k)
    damping = solvent_kinematic_viscosity(fluid) * k + 1.0 / max(row[1] for row in rows)
    return (4.0 * damping / (c2**2 * k**2)) ** (1.0 / 3.0)


@functools.lru_cache(maxsize=64)
def _implicit_elastic_limit(k_max: float, nu_s: float, elastic: tuple, relaxation: tuple, integrator: str) -> float:
    return largest_stable_step(k_max, nu_s, list(elastic), list(relaxation), integrator, samples=201,
                               iterations=36, implicit_solvent=True)


def extrapolated_midpoint_cost(limits: dict[str, float], pc_elastic: float | None = None) -> float:
    """Right-hand-side evaluations of the extrapolated midpoint with these limits, over the
    predictor-corrector's: the latter's damped limits (viscous, relaxation) are 1 / damped_limit_scale
    times larger, its elastic limit is pc_elastic (elastic_limit), and it evaluates twice a step."""
    scale = 1.0 / damped_limit_scale("extrapolated_midpoint")
    pc = {k: v * (scale if k in ("viscous", "relaxation") else 1.0) for k, v in limits.items()}
    if "elastic" in pc and pc_elastic is not None:
        pc["elastic"] = pc_elastic
    return min(pc.values()) / (2.0 * min(limits.values()))


def mode_parameters(fluid) -> np.ndarray:
    """(modes, 5) parameter rows of a viscoelastic Fluid section: (G0, lambda, then the model's own
    parameters), as its model module gives them (csph.physics.models)."""
    return np.asarray(model_of(fluid).parameter_rows(fluid), dtype=np.float64)


def estimated_particles(case: Case) -> tuple[float, float]:
    """(fluid, wall) particle counts the scene builder will make, roughly and from above: fluid blocks
    by their bounding boxes, box and cylinder walls by their area times the layers. Plane and STL walls
    are left out (bounded by the other geometry)."""
    d0 = case.particles.spacing
    dim = case.dimension
    layers = case.wall_particles.layers
    if layers == "auto":
        layers = math.ceil(2.0 * case.particles.smoothing_ratio) + 1
    fluid = sum(math.prod(hi - lo for lo, hi in zip(b.min, b.max)) / d0**dim for b in case.fluid_blocks)
    wall = 0.0
    for w in case.walls:
        wall += w.estimated_particles(dim, d0, layers)
    return fluid, wall


def counts_by_kind(kind) -> dict[str, int]:
    """Particles of each kind in a `kind` array (csph.sph.kinds), by name; the counts of a scene, a run and
    `csph validate`."""
    kind = np.asarray(kind)
    return {
        "fluid": int(np.count_nonzero(kind == FLUID)),
        "wall": int(np.count_nonzero(kind == WALL)),
        "inlet_reserve": int(np.count_nonzero(kind == RESERVE)),
    }


def bytes_per_particle(case: Case) -> int:
    """Measured Newtonian figure plus what a viscoelastic or corrected run adds per particle."""
    extra = 0
    real = 4 if case.scheme.precision == "float32" else 8
    if case.fluid.model != "newtonian" and case.fluid.modes:
        components = 4 if case.dimension == 2 else 6
        # stress, its rate and its start copy; the log form adds psi's copy at the start of the step
        arrays = 4 if case.scheme.polymer_stress_form == "log_conformation" else 3
        extra += arrays * len(case.fluid.modes) * components * real
    if case.scheme.gradient != "tsph":
        extra += case.dimension**2 * real + 1  # A^-1 and the branch flag
    if case.time.integrator == "extrapolated_midpoint":
        # the rates before the last: acceleration and density rate (and the polymer stress rate)
        extra += (case.dimension + 1) * real
        if case.fluid.model != "newtonian" and case.fluid.modes:
            extra += len(case.fluid.modes) * (4 if case.dimension == 2 else 6) * real
    base = BYTES_PER_PARTICLE if real == 8 else BYTES_PER_PARTICLE_FLOAT32
    return int(base) + extra


@dataclass(frozen=True)
class Derived:
    """Derived numbers of a case (SI units)."""

    dim: int
    d0: float  # particle spacing [m]
    h: float  # smoothing length [m]
    support_radius: float  # 2h [m]
    sound_speed: float  # c [m/s]
    kinematic_viscosity: float  # nu [m^2/s]
    body_force_magnitude: float  # |g| [m/s^2]
    dt_acoustic: float  # acoustic_factor h / c [s]
    dt_viscous: float  # viscous_factor h^2 / nu_s [s] (nu_s: solvent_kinematic_viscosity)
    dt_force: float | None  # force_factor sqrt(h / g) [s]; None without a body force
    dt_relaxation: float | None  # 0.25 of the shortest polymer relaxation time [s]; None for Newtonian
    dt_limit: float  # the smallest limit [s]
    dt_binding: str  # "acoustic" | "viscous" | "force" | "relaxation" | "elastic"
    dt_fixed: bool  # time.step was given
    dt: float  # the fixed step, or the first adaptive step, estimated with max|u| = U [s]
    reference_velocity: float  # U [m/s]
    reference_velocity_source: str
    reference_length: float  # L [m]
    reference_length_source: str
    reynolds: float  # U L / nu
    mach: float  # U / c
    estimated_steps: int  # ceil(end / dt), at most time.max_steps
    estimated_fluid_particles: int  # from the block lattices
    weissenberg: float | None = None  # lambda_max U / L; None for Newtonian
    dt_elastic: float | None = None  # the polymer's elastic-wave limit [s] (elastic_limit); None for Newtonian
    implicit_viscosity: bool = False  # time.viscosity: implicit, which removes dt_viscous from the limits

    @property
    def limits(self) -> dict[str, float]:
        """The time-step limits that apply, by name."""
        out = {"acoustic": self.dt_acoustic}
        if not self.implicit_viscosity and math.isfinite(self.dt_viscous):
            out["viscous"] = self.dt_viscous
        if self.dt_force is not None:
            out["force"] = self.dt_force
        if self.dt_relaxation is not None:
            out["relaxation"] = self.dt_relaxation
        if self.dt_elastic is not None:
            out["elastic"] = self.dt_elastic
        return out


def _corners(block: FluidBlock):
    return [list(c) for c in itertools.product(*zip(block.min, block.max))]


def block_max_speed(block: FluidBlock) -> float:
    """Largest initial |u| in a block (a linear field's largest |u| on a box is at a corner)."""
    v = block.velocity
    if v is None:
        return 0.0
    if isinstance(v, UniformVelocity):
        return math.sqrt(sum(x * x for x in v.value))
    if isinstance(v, TaylorGreenVelocity):
        return abs(v.amplitude)
    if isinstance(v, RotationVelocity):
        omega = v.angular_velocity
        omega = [0.0, 0.0, omega] if not isinstance(omega, list) else list(omega) + [0.0] * (3 - len(omega))
        best = 0.0
        for corner in _corners(block):
            rel = [corner[a] - v.centre[a] if a < len(v.centre) else 0.0 for a in range(len(corner))]
            rel += [0.0] * (3 - len(rel))
            u = [omega[1] * rel[2] - omega[2] * rel[1], omega[2] * rel[0] - omega[0] * rel[2],
                 omega[0] * rel[1] - omega[1] * rel[0]]
            best = max(best, math.sqrt(sum(x * x for x in u)))
        if block.type in ("cylinder", "ellipsoid"):
            # the round block reaches no corner: bound |u| by |Omega| times the farthest point of its disc
            half = [0.5 * (hi - lo) for lo, hi in zip(block.min, block.max)]
            mid = [0.5 * (hi + lo) for lo, hi in zip(block.min, block.max)]
            off = math.sqrt(sum((m - c) ** 2 for m, c in zip(mid, v.centre)))
            # a 2D disc reaches its radius; otherwise the half-diagonal bounds the reach
            reach = max(half) if block.type == "cylinder" and len(half) == 2 else math.sqrt(sum(h * h for h in half))
            best = min(best, math.sqrt(sum(x * x for x in omega)) * (off + reach))
        return best
    if isinstance(v, LinearVelocity):
        dim = len(v.gradient)
        origin = v.origin if v.origin is not None else [0.0] * dim
        base = v.value if v.value is not None else [0.0] * dim
        best = 0.0
        for corner in _corners(block):
            rel = [corner[b] - origin[b] for b in range(min(dim, len(corner), len(origin)))]
            u = [
                base[a] + sum(v.gradient[a][b] * rel[b] for b in range(min(len(rel), len(v.gradient[a]))))
                for a in range(min(dim, len(base)))
            ]
            best = max(best, math.sqrt(sum(x * x for x in u)))
        return best
    return 0.0


def _gravity(case: Case) -> list[float]:
    return list(case.body_force) if case.body_force is not None else [0.0] * case.dimension


def _extent_along(block: FluidBlock, direction: list[float]) -> float:
    return sum(abs(d) * (hi - lo) for d, lo, hi in zip(direction, block.min, block.max))


def reference_velocity(case: Case) -> tuple[float, str]:
    """U and where it came from (see the module docstring)."""
    if case.reference.velocity is not None:
        return case.reference.velocity, "reference.velocity"
    u_init = max((block_max_speed(b) for b in case.fluid_blocks), default=0.0)
    u_inlet = max((inlet_peak_speed(i, case.dimension) for i in case.inlets), default=0.0)
    source = "largest initial speed"
    if u_inlet > u_init:
        u_init, source = u_inlet, "largest inflow speed"
    g = _gravity(case)
    gmag = math.sqrt(sum(x * x for x in g))
    u_fall = 0.0
    if gmag > 0:
        unit = [x / gmag for x in g]
        height = max((_extent_along(b, unit) for b in case.fluid_blocks), default=0.0)
        u_fall = math.sqrt(2.0 * gmag * height)
    if u_init == 0.0 and u_fall == 0.0:
        return 0.0, "fluid at rest without body force"
    if u_init >= u_fall:
        return u_init, source
    return u_fall, "sqrt(2 |g| H), H the tallest fluid block along the body force"


def reference_length(case: Case) -> tuple[float, str]:
    """L and where it came from (see the module docstring)."""
    if case.reference.length is not None:
        return case.reference.length, "reference.length"
    if not case.fluid_blocks:
        return min(min(inlet_widths(i)) for i in case.inlets), "narrowest inlet"
    largest = max(case.fluid_blocks, key=lambda b: math.prod(hi - lo for lo, hi in zip(b.min, b.max)))
    return min(hi - lo for lo, hi in zip(largest.min, largest.max)), "smallest extent of the largest fluid block"


def inlet_widths(inlet) -> list[float]:
    return [inlet.diameter] if inlet.shape == "circle" else list(inlet.size)


def inlet_area(inlet, dim: int) -> float:
    """Exit area A [m^2; in 2D the slot width, m]."""
    if dim == 2:
        return inlet.diameter
    if inlet.shape == "circle":
        return math.pi * inlet.diameter**2 / 4
    return inlet.size[0] * inlet.size[1]


def speed_factor(inlet: Inlet, t: float) -> float:
    """The profile's factor at time t, zero outside [start, stop)."""
    if t < inlet.start or (inlet.stop is not None and t >= inlet.stop):
        return 0.0
    if not inlet.profile:
        return 1.0
    times = [p[0] for p in inlet.profile]
    values = [p[1] for p in inlet.profile]
    return float(np.interp(t, times, values))


def inlet_volume(inlet, dim: int, t_end: float, samples: int = 2001) -> float:
    """Volume an inlet brings in by t_end, the integral of U(t) A [m^3; 2D m^2]."""
    base = inlet.velocity if inlet.velocity is not None else inlet.flow_rate / inlet_area(inlet, dim)
    times = [t_end * k / (samples - 1) for k in range(samples)]
    factors = [speed_factor(inlet, t) for t in times]
    integral = sum(0.5 * (factors[k] + factors[k + 1]) * (times[k + 1] - times[k]) for k in range(samples - 1))
    return base * inlet_area(inlet, dim) * integral


def inlet_peak_speed(inlet, dim: int) -> float:
    """Largest inflow speed over the profile [m/s]."""
    base = inlet.velocity if inlet.velocity is not None else inlet.flow_rate / inlet_area(inlet, dim)
    factor = max((p[1] for p in inlet.profile), default=1.0) if inlet.profile else 1.0
    return base * factor


def lattice_count(block: FluidBlock, d0: float) -> int:
    """Particles on the block's lattice: round(extent / d0) per axis, at least one (a cylinder: its area)."""
    if block.type == "cylinder":
        dim = len(block.min)
        axis = "xyz".index(block.axis) if dim == 3 else None
        cross = [a for a in range(dim) if a != axis]
        radius = 0.5 * (block.max[cross[0]] - block.min[cross[0]])
        count = math.pi * (radius**2 - block.inner_radius**2) / d0**2
        if axis is not None:
            count *= _lattice_points((block.max[axis] - block.min[axis]) / d0)
        return _lattice_points(count)
    return math.prod(_lattice_points((hi - lo) / d0) for lo, hi in zip(block.min, block.max))


def _lattice_points(count: float):
    """At least one; infinity for a count beyond any machine (a spacing of 1e-300 m), which the size
    check then refuses with a message."""
    return max(1, int(round(count))) if math.isfinite(count) and count < 1e300 else math.inf


def derive(case: Case) -> Derived:
    """Derived numbers of a validated case."""
    d0 = case.particles.spacing
    h = case.particles.smoothing_ratio * d0
    c = case.equation_of_state.sound_speed
    nu = case.fluid.kinematic_viscosity
    t = case.time
    g = math.sqrt(sum(x * x for x in _gravity(case)))
    u, u_src = reference_velocity(case)
    length, l_src = reference_length(case)

    dt_a = acoustic_limit(t.acoustic_factor, h, c)
    dt_v = viscous_limit(t.viscous_factor, h, solvent_kinematic_viscosity(case.fluid), t.integrator)
    dt_f = force_limit(t.force_factor, h, g) if g > 0 else None
    implicit = t.viscosity == "implicit"
    limits = {"acoustic": dt_a} if implicit or not math.isfinite(dt_v) else {"acoustic": dt_a, "viscous": dt_v}
    if dt_f is not None:
        limits["force"] = dt_f
    dt_r = relaxation_limit(case.fluid, t.integrator)
    wi = None
    if dt_r is not None:
        limits["relaxation"] = dt_r
        wi = max(m.relaxation_time for m in case.fluid.modes) * u / length
    dt_e = elastic_limit(case.fluid, t.viscous_factor, h, t.integrator, implicit)
    if dt_e is not None:
        limits["elastic"] = dt_e
    binding = min(limits, key=limits.__getitem__)
    dt_limit = limits[binding]
    if t.step is not None:
        dt = t.step
    else:
        dt = min(acoustic_limit(t.acoustic_factor, h, c, u), math.inf if implicit else dt_v,
                 dt_f if dt_f is not None else math.inf,
                 dt_r if dt_r is not None else math.inf, dt_e if dt_e is not None else math.inf)
    try:
        steps = max(1, math.ceil(t.end / dt * (1 - 1e-12)))
    except (OverflowError, ZeroDivisionError, ValueError):
        # a step that underflows to zero or a span of steps beyond counting: report it as unbounded
        steps = math.inf
    if t.max_steps is not None:
        steps = min(steps, t.max_steps)
    return Derived(
        dim=case.dimension,
        d0=d0,
        h=h,
        support_radius=2.0 * h,
        sound_speed=c,
        kinematic_viscosity=nu,
        body_force_magnitude=g,
        dt_acoustic=dt_a,
        dt_viscous=dt_v,
        dt_force=dt_f,
        dt_relaxation=dt_r,
        dt_limit=dt_limit,
        dt_binding=binding,
        dt_fixed=t.step is not None,
        dt=dt,
        reference_velocity=u,
        reference_velocity_source=u_src,
        reference_length=length,
        reference_length_source=l_src,
        reynolds=u * length / nu,
        mach=u / c,
        estimated_steps=steps,
        estimated_fluid_particles=sum(lattice_count(b, d0) for b in case.fluid_blocks),
        weissenberg=wi,
        dt_elastic=dt_e,
        implicit_viscosity=implicit,
    )


def wall_layer_count(case: Case) -> int:
    """Layers of wall particles; 'auto' fills the kernel support of the first fluid layer."""
    wp = case.wall_particles
    if wp.layers != "auto":
        return int(wp.layers)
    d0 = case.particles.spacing
    support = 2.0 * case.particles.smoothing_ratio * d0
    return max(1, math.ceil((support - 0.5 * d0) / (wp.spacing_across * d0) - 1e-9))


def motion_displacement(motion, t0: float, t1: float) -> np.ndarray:
    """How far a wall with this motion moves between times t0 and t1 [m]."""
    end = math.inf if motion.end is None else motion.end
    moving = max(0.0, min(t1, end) - max(t0, motion.start))
    return moving * np.asarray(motion.velocity, dtype=float)


def motion_velocity(motion, t: float) -> np.ndarray:
    """Velocity of a wall with this motion at time t [m/s]."""
    end = math.inf if motion.end is None else motion.end
    v = np.asarray(motion.velocity, dtype=float)
    return v if motion.start <= t < end else np.zeros_like(v)
