"""Consistency rules a schema alone cannot express.

`check_case(loaded)` returns (errors, warnings). Each error is one line,
`location: dotted.path: what is wrong (got value); how to fix it`. The rules:

- every vector has `dimension` entries, and box faces named in `open` exist in
  that dimension (no +z in 2D);
- a wall must not close a periodic axis (box faces normal to it must be open,
  no plane wall normal to it);
- with a domain, every fluid block lies inside it;
- with box walls, every fluid block lies inside one of the boxes (open faces do
  not bound); every block is on the fluid side of every plane wall. A block
  touching a wall surface is fine (the scene places particles d0/2 inside);
  one reaching past it overlaps the wall;
- fluid blocks do not overlap each other;
- a fixed time step does not exceed the stability limits (see derived.py), and reaching the end time
  takes at most MAX_STEPS (1e12) steps.

The scene builder (csph.scene.build) checks what needs the particles or the STL surfaces: that no
fluid block reaches into a block wall, and that every inlet opens into the container and points
into it (csph.scene.region).

Warnings: a Mach number above 0.1, the quadratic equation of state with a free
surface, and a hydrostatic start without a body force.
"""

from __future__ import annotations

import math

from csph.case.derived import derive, estimated_particles, solvent_kinematic_viscosity, wall_layer_count
from csph.case.loader import LoadedCase, format_value
from csph.case.schema import (
    AXES,
    Case,
    LinearVelocity,
    RotationVelocity,
    UniformVelocity,
)
from csph.physics.models import model_of
from csph.sph.search import search_radius

__all__ = ["check_case", "has_free_surface", "holds_fluid_volume", "shifting_detects_surfaces"]

MACH_LIMIT = 0.1
# more steps than this is a case of absurd scales (a year of simulated time, a nanometre spacing): at a
# million particle-steps a second, 1e12 steps of even one particle take eleven days
MAX_STEPS = 1e12
# below this solvent Reynolds number the viscous traction at a free surface shapes the flow (jets buckle)
MORRIS_FREE_SURFACE_RE = 10.0


def _g(x: float) -> str:
    return f"{x:.4g}"


def _c(x: float) -> str:
    """A coordinate as given (all its digits, no trailing .0)."""
    return f"{x:.15g}"


def _floor_sig(x: float, digits: int = 3) -> float:
    """x rounded down to `digits` significant digits: a suggested maximum that is surely allowed."""
    e = math.floor(math.log10(x)) - (digits - 1)
    m = math.floor(x / 10.0**e) * 10.0**e
    rounded = float(f"{m:.{digits}g}")
    return rounded if rounded <= x else m


def _ceil_sig(x: float, digits: int = 3) -> float:
    """x rounded up to `digits` significant digits: a suggested minimum that surely suffices."""
    e = math.floor(math.log10(x)) - (digits - 1)
    m = math.ceil(x / 10.0**e) * 10.0**e
    rounded = float(f"{m:.{digits}g}")
    return rounded if rounded >= x else m


def _scale(case: Case) -> float:
    coords = [abs(x) for b in case.fluid_blocks for x in (*b.min, *b.max)]
    for w in case.walls:
        coords += w.coordinates()
    if case.domain is not None:
        coords += [abs(x) for x in (*case.domain.min, *case.domain.max)]
    return max(coords + [case.particles.spacing])


def _periodic_axes(case: Case) -> list[int]:
    if case.domain is None or case.domain.periodic is None:
        return []
    return [a for a, p in enumerate(case.domain.periodic) if p]


def _volume(lo, hi) -> float:
    return math.prod(b - a for a, b in zip(lo, hi))


def _vectors(case: Case):
    """(path, value, what) of every vector whose length must equal the dimension."""
    if case.domain is not None:
        yield ("domain", "min"), case.domain.min
        yield ("domain", "max"), case.domain.max
        if case.domain.periodic is not None:
            yield ("domain", "periodic"), case.domain.periodic
    for i, w in enumerate(case.walls):
        for key, value in w.vectors():
            yield ("walls", i) + key, value
    for j, b in enumerate(case.fluid_blocks):
        yield ("fluid_blocks", j, "min"), b.min
        yield ("fluid_blocks", j, "max"), b.max
        v = b.velocity
        if isinstance(v, UniformVelocity):
            yield ("fluid_blocks", j, "velocity", "value"), v.value
        elif isinstance(v, LinearVelocity):
            if v.value is not None:
                yield ("fluid_blocks", j, "velocity", "value"), v.value
            if v.origin is not None:
                yield ("fluid_blocks", j, "velocity", "origin"), v.origin
        elif isinstance(v, RotationVelocity):
            yield ("fluid_blocks", j, "velocity", "centre"), v.centre
    for k, inlet in enumerate(case.inlets):
        yield ("inlets", k, "centre"), inlet.centre
        yield ("inlets", k, "direction"), inlet.direction
        if inlet.orientation is not None:
            yield ("inlets", k, "orientation"), inlet.orientation
    if case.body_force is not None:
        yield ("body_force",), case.body_force


def _dimension_errors(loaded: LoadedCase) -> list[str]:
    case = loaded.case
    dim = case.dimension
    errors = []
    for path, value in _vectors(case):
        if len(value) != dim:
            errors.append(
                loaded.problem(
                    path,
                    f"has {len(value)} entries but the case is {dim}D (dimension: {dim}); give one per axis",
                    value,
                )
            )
    for j, b in enumerate(case.fluid_blocks):
        v = b.velocity
        if isinstance(v, LinearVelocity):
            path = ("fluid_blocks", j, "velocity", "gradient")
            if len(v.gradient) != dim:
                errors.append(
                    loaded.problem(
                        path,
                        f"has {len(v.gradient)} rows but the case is {dim}D; give {dim} rows of {dim} numbers, "
                        f"row a holding du_a/dx_b",
                        v.gradient,
                    )
                )
            for r, row in enumerate(v.gradient):
                if len(row) != dim:
                    errors.append(
                        loaded.problem(
                            path + (r,), f"has {len(row)} entries but the case is {dim}D; give {dim} per row", row
                        )
                    )
    for i, w in enumerate(case.walls):
        errors += [loaded.problem(("walls", i) + key, *rest) for key, *rest in w.shape_problems(i, dim)]
    for j, b in enumerate(case.fluid_blocks):
        path = ("fluid_blocks", j)
        if b.type == "cylinder":
            cross = [a for a in range(dim) if dim == 2 or AXES[a] != b.axis]
            widths = [b.max[a] - b.min[a] for a in cross]
            if abs(widths[0] - widths[1]) > 1e-9 * max(widths):
                errors.append(loaded.problem(path + ("max",), f"a cylinder block needs a square cross-section "
                                             f"normal to its axis, but it is {_c(widths[0])} m by {_c(widths[1])} m "
                                             f"along {AXES[cross[0]]} and {AXES[cross[1]]}; make both extents the "
                                             f"diameter", b.max))
            elif b.inner_radius >= 0.5 * widths[0]:
                errors.append(loaded.problem(path + ("inner_radius",), f"the core radius must be below the radius "
                                             f"{_c(0.5 * widths[0])} m (half the block's width)", b.inner_radius))
        else:
            if b.lattice == "rings":
                errors.append(loaded.problem(path + ("lattice",), f"a ring lattice needs type: cylinder (this block is "
                                             f"a {b.type}); set fluid_blocks.{j}.type: cylinder or lattice: cartesian",
                                             b.lattice))
            if b.inner_radius:
                errors.append(loaded.problem(path + ("inner_radius",), f"inner_radius applies to type: cylinder only "
                                             f"(this block is a {b.type})", b.inner_radius))
        v = b.velocity
        if isinstance(v, RotationVelocity):
            w_ = v.angular_velocity
            if dim == 2 and isinstance(w_, list):
                errors.append(loaded.problem(path + ("velocity", "angular_velocity"), "in 2D the angular velocity is "
                                             "one number [rad/s], counter-clockwise positive", w_))
            if dim == 3 and (not isinstance(w_, list) or len(w_) != 3):
                errors.append(loaded.problem(path + ("velocity", "angular_velocity"), "in 3D the angular velocity is "
                                             "a vector of 3 numbers [rad/s], e.g. [0, 0, 2]", w_))
    return errors


def _fluid_errors(loaded: LoadedCase) -> list[str]:
    """Consistency of the polymer modes (each model's own fields are checked by its section in the schema,
    csph.physics.models)."""
    fluid = loaded.case.fluid
    errors = []
    if not fluid.modes:
        return errors
    for k, mode in enumerate(fluid.modes):
        path = ("fluid", "modes", k)
        if (mode.share is None) == (mode.modulus is None):
            errors.append(loaded.problem(
                path, "give exactly one of share (of the polymer viscosity) and modulus G0 [Pa]",
                {"share": mode.share, "modulus": mode.modulus}))
    if errors:
        return errors
    by_share = [m.share is not None for m in fluid.modes]
    if any(by_share) and not all(by_share):
        errors.append(loaded.problem(
            ("fluid", "modes"), "give every mode a share, or every mode a modulus, not a mix",
            [("share" if b else "modulus") for b in by_share]))
    elif all(by_share):
        total = sum(m.share for m in fluid.modes)
        if abs(total - 1.0) > 1e-9:
            errors.append(loaded.problem(
                ("fluid", "modes"), f"the modes' shares of the polymer viscosity sum to {_g(total)}, not 1",
                [m.share for m in fluid.modes]))
    elif fluid.solvent_ratio is not None:
        eta_p = (1.0 - fluid.solvent_ratio) * fluid.density * fluid.kinematic_viscosity
        from_modes = sum(m.modulus * m.relaxation_time for m in fluid.modes)
        if abs(from_modes - eta_p) > 1e-6 * eta_p:
            errors.append(loaded.problem(
                ("fluid", "modes"),
                f"the modes give a polymer viscosity sum(G0 lambda0b) = {_g(from_modes)} Pa s, but "
                f"(1 - solvent_ratio) density kinematic_viscosity = {_g(eta_p)} Pa s; make them agree, or give "
                f"shares instead of moduli",
                [m.modulus for m in fluid.modes]))
    return errors


def _drop_errors(loaded: LoadedCase) -> list[str]:
    """drop_pressure needs an ellipsoid with a diagonal, divergence-free linear velocity about its centre."""
    errors = []
    for j, b in enumerate(loaded.case.fluid_blocks):
        if not b.drop_pressure:
            continue
        path = ("fluid_blocks", j, "drop_pressure")
        v = b.velocity
        if b.type != "ellipsoid":
            errors.append(loaded.problem(path, "drop_pressure needs type: ellipsoid", b.type))
            continue
        if not isinstance(v, LinearVelocity):
            errors.append(loaded.problem(path, "drop_pressure needs a linear velocity u_i = A_i (x_i - c_i), "
                                               "e.g. velocity: {type: linear, gradient: [[-100, 0], [0, 100]], "
                                               "origin: <the centre>}"))
            continue
        dim = len(v.gradient)
        off = max(abs(v.gradient[a][c]) for a in range(dim) for c in range(dim) if a != c)
        trace = sum(v.gradient[a][a] for a in range(dim))
        scale = max(abs(v.gradient[a][a]) for a in range(dim)) or 1.0
        gpath = ("fluid_blocks", j, "velocity", "gradient")
        if off > 1e-12 * scale:
            errors.append(loaded.problem(gpath, "drop_pressure needs a diagonal velocity gradient", v.gradient))
        elif abs(trace) > 1e-9 * scale:
            errors.append(loaded.problem(gpath, f"drop_pressure needs a divergence-free field: the diagonal sums to "
                                                f"{_g(trace)} 1/s, not 0", v.gradient))
        centre = [0.5 * (lo + hi) for lo, hi in zip(b.min, b.max)]
        origin = v.origin if v.origin is not None else [0.0] * dim
        if any(abs(o - c) > 1e-9 * max(1.0, abs(c)) for o, c in zip(origin, centre)) or (
                v.value is not None and any(abs(x) > 0 for x in v.value)):
            errors.append(loaded.problem(("fluid_blocks", j, "velocity", "origin"),
                                         f"drop_pressure needs the velocity to vanish at the ellipsoid's centre "
                                         f"{format_value(centre)}: set origin to it and no value", origin))
    return errors


def _periodic_errors(loaded: LoadedCase) -> list[str]:
    case = loaded.case
    errors = []
    periodic = _periodic_axes(case)
    h = case.particles.smoothing_ratio * case.particles.spacing
    radius = search_radius(h)
    for a in periodic:
        length = case.domain.max[a] - case.domain.min[a]
        if length < 3 * radius:
            errors.append(
                loaded.problem(
                    ("domain", "max"),
                    f"periodic axis {AXES[a]} is {_g(length)} m long, shorter than three neighbour-search radii "
                    f"(3 x 2.2 h = {_g(3 * radius)} m with h = {_g(h)} m); make the domain at least "
                    f"{_g(3 * radius)} m long along {AXES[a]}, or the spacing finer",
                    case.domain.max,
                )
            )
    if periodic:
        text = format_value(case.domain.periodic)
        for i, w in enumerate(case.walls):
            errors += [loaded.problem(("walls", i) + key, *rest) for key, *rest in w.periodic_problems(i, periodic, text)]
    return errors


def _geometry_errors(loaded: LoadedCase) -> list[str]:
    case = loaded.case
    dim = case.dimension
    tol = 1e-9 * _scale(case)
    errors = []

    for j, b in enumerate(case.fluid_blocks):
        bpath = ("fluid_blocks", j)
        # the domain
        if case.domain is not None:
            dom = case.domain
            for a in range(dim):
                if b.min[a] < dom.min[a] - tol:
                    errors.append(
                        loaded.problem(
                            bpath + ("min",),
                            f"fluid outside the domain: on {AXES[a]} the block starts at {_c(b.min[a])} but "
                            f"domain.min is {_c(dom.min[a])}; set fluid_blocks.{j}.min.{a} >= {_c(dom.min[a])} "
                            f"or widen the domain",
                            b.min,
                        )
                    )
                if b.max[a] > dom.max[a] + tol:
                    errors.append(
                        loaded.problem(
                            bpath + ("max",),
                            f"fluid outside the domain: on {AXES[a]} the block ends at {_c(b.max[a])} but "
                            f"domain.max is {_c(dom.max[a])}; set fluid_blocks.{j}.max.{a} <= {_c(dom.max[a])} "
                            f"or widen the domain",
                            b.max,
                        )
                    )
        # the rules that weigh all the walls of one type together (boxes: the block inside one of them)
        for kind in dict.fromkeys(type(w) for w in case.walls):
            members = [(i, w) for i, w in enumerate(case.walls) if type(w) is kind]
            errors += [loaded.problem(path, *rest) for path, *rest in kind.group_block_problems(members, j, b, dim, tol)]
        # each wall's own rule on the block (a plane: on the side its normal points to)
        for i, w in enumerate(case.walls):
            errors += [loaded.problem(path, *rest) for path, *rest in w.fluid_block_problems(i, j, b, dim, tol)]
    # blocks overlapping each other
    blocks = case.fluid_blocks
    for j in range(len(blocks)):
        for k in range(j + 1, len(blocks)):
            b, c = blocks[j], blocks[k]
            lo = [max(b.min[a], c.min[a]) for a in range(dim)]
            hi = [min(b.max[a], c.max[a]) for a in range(dim)]
            if all(hi[a] - lo[a] > tol for a in range(dim)):
                errors.append(
                    loaded.problem(
                        ("fluid_blocks", k),
                        f"fluid blocks {j} and {k} overlap on [{format_value(lo)}, {format_value(hi)}], where "
                        f"particles would sit twice; make them touch at most",
                    )
                )
    return errors


def _block_errors(loaded: LoadedCase) -> list[str]:
    """Block walls must hold the wall layers across every extent (fluid on one side sees the whole
    support filled) and may not move faster than sound."""
    case = loaded.case
    d0 = case.particles.spacing
    layers = wall_layer_count(case)
    thickness = layers * case.wall_particles.spacing_across * d0
    c = case.equation_of_state.sound_speed
    errors = []
    for i, w in enumerate(case.walls):
        errors += [loaded.problem(("walls", i) + key, *rest)
                   for key, *rest in w.layer_problems(i, case.dimension, layers, thickness, d0)]
    for i, w in enumerate(case.walls):
        if w.slip == "free_slip" and case.wall_particles.treatment != "mirror":
            errors.append(loaded.problem(
                ("walls", i, "slip"),
                "a free-slip wall takes the fluid's tangential velocity at each wall particle's mirror point, "
                "which only mirror walls have; set wall_particles.treatment: mirror, or slip: no_slip",
                w.slip))
    for i, w, speed in _moving_blocks(case):
        if speed >= c:
            errors.append(loaded.problem(
                ("walls", i, "motion", "velocity"),
                f"the wall moves at {_g(speed)} m/s, not below the sound speed {_g(c)} m/s: the weakly "
                f"compressible fluid cannot follow it; raise equation_of_state.sound_speed above "
                f"{_g(speed / MACH_LIMIT)} m/s (Mach {MACH_LIMIT}) or slow the wall",
                w.motion.velocity))
    return errors


def _moving_blocks(case):
    """(index, wall, speed) of each wall with a motion."""
    for i, w in enumerate(case.walls):
        if getattr(w, "motion", None) is not None:
            yield i, w, math.sqrt(sum(v * v for v in w.motion.velocity))


def _inlet_errors(loaded: LoadedCase) -> list[str]:
    case = loaded.case
    dim = case.dimension
    d0 = case.particles.spacing
    errors = []
    if not case.fluid_blocks and not case.inlets:
        errors.append(loaded.problem(("fluid_blocks",), "the case has no fluid: give fluid_blocks, inlets or both"))
    elif case.scheme.fluid_volume == "held" and has_free_surface(case):
        errors.append(loaded.problem(
            ("scheme", "fluid_volume"),
            "a held fluid volume needs a confined flow, and this case's fluid has a free surface (an inlet, or "
            "a fluid block that does not fill its container or the periodic domain), whose volume changes as "
            "the fluid moves; use fluid_volume: auto or free", case.scheme.fluid_volume))
    for k, inlet in enumerate(case.inlets):
        path = ("inlets", k)
        n = math.sqrt(sum(x * x for x in inlet.direction))
        if n == 0.0:
            errors.append(loaded.problem(path + ("direction",), "the inflow direction must be a non-zero vector, "
                                         "like [0, 0, -1]", inlet.direction))
            continue
        if dim == 2 and inlet.shape != "circle":
            errors.append(loaded.problem(path + ("shape",), "a 2D inlet is a slot: use shape: circle with its "
                                         "width as diameter", inlet.shape))
        widths = [inlet.diameter] if inlet.shape == "circle" else list(inlet.size)
        narrow = min(widths)
        if narrow < 3.0 * d0 * (1 - 1e-9):
            key = "diameter" if inlet.shape == "circle" else "size"
            errors.append(loaded.problem(path + (key,), f"the inlet is {_c(narrow)} m across, narrower than 3 "
                                         f"particles (3 d0 = {_g(3 * d0)} m); widen it or set particles.spacing "
                                         f"<= {_floor_sig(narrow / 4):.3g} (4 particles across)",
                                         inlet.diameter if inlet.shape == "circle" else inlet.size))
        if inlet.orientation is not None:
            o = inlet.orientation
            on = math.sqrt(sum(x * x for x in o))
            if on == 0.0 or abs(sum(a * b for a, b in zip(o, inlet.direction))) > 1e-6 * on * n:
                errors.append(loaded.problem(path + ("orientation",), "the orientation must be a non-zero vector "
                                             "normal to the inflow direction", o))
        if case.domain is not None:
            outside = [AXES[a] for a in range(dim) if not case.domain.min[a] - 1e-9 <= inlet.centre[a]
                       <= case.domain.max[a] + 1e-9]
            if outside:
                errors.append(loaded.problem(path + ("centre",), f"the inlet's exit lies outside the domain along "
                                             f"{', '.join(outside)}; move it inside [{format_value(case.domain.min)}, "
                                             f"{format_value(case.domain.max)}]", inlet.centre))
    return errors


def _time_step_errors(loaded: LoadedCase, derived) -> list[str]:
    case = loaded.case
    step = case.time.step
    if step is None or step <= derived.dt_limit * (1 + 1e-12):
        return []
    t = case.time
    names = {
        "acoustic": f"acoustic {_g(t.acoustic_factor)} h/c = {_g(derived.dt_acoustic)} s",
        "viscous": f"viscous {_g(t.viscous_factor)} h^2/"
                   f"{'nu' if case.fluid.model == 'newtonian' else '(beta0 nu0)'} = {_g(derived.dt_viscous)} s",
        "force": f"force {_g(t.force_factor)} sqrt(h/|g|) = {_g(derived.dt_force or 0.0)} s",
        "relaxation": f"relaxation = {_g(derived.dt_relaxation or 0.0)} s",
        "elastic": f"elastic = {_g(derived.dt_elastic or 0.0)} s",
    }
    parts = []
    for name in derived.limits:
        text = names[name]
        if name == derived.dt_binding:
            text += " (binding)"
        parts.append(text)
    return [
        loaded.problem(
            ("time", "step"),
            f"fixed time step {_c(step)} s is above the stability limit {_g(derived.dt_limit)} s set by the "
            f"{derived.dt_binding} limit (h = {_g(derived.h)} m; limits: {', '.join(parts)}); remove time.step to "
            f"use the adaptive step, or set time.step <= {_floor_sig(derived.dt_limit):.3g}",
            step,
        )
    ]


def _step_count_errors(loaded: LoadedCase, derived) -> list[str]:
    """A run that would need more than MAX_STEPS steps to reach time.end."""
    steps = derived.estimated_steps
    if steps <= MAX_STEPS:
        return []
    t = loaded.case.time
    how = "the fixed time.step" if derived.dt_fixed else f"the {derived.dt_binding} limit"
    count = f"about {steps:.3g} steps" if math.isfinite(steps) else "more steps than can be counted"
    most = f"{MAX_STEPS:.0e}".replace("+", "")
    return [
        loaded.problem(
            ("time", "end"),
            f"reaching time.end = {_c(t.end)} s takes {count} of dt = {_g(derived.dt)} s (set by {how}, with "
            f"h = {_g(derived.h)} m), more than the {most} steps csph runs; shorten time.end, coarsen "
            f"particles.spacing, check that every value is in SI units, or stop early with time.max_steps",
            t.end,
        )
    ]


def has_free_surface(case: Case) -> bool:
    """Whether some fluid meets empty space (an inlet's jet, or a block not filling its closed box or the
    domain)."""
    if case.inlets:
        return True
    dim = case.dimension
    tol = 1e-9 * _scale(case)
    periodic = set(_periodic_axes(case))
    containers = sorted((w.container_rank(), i) for i, w in enumerate(case.walls) if w.container_rank() is not None)
    held: dict[int, list] = {}  # the fluid blocks of each container (by wall index; -1 the domain)
    for b in case.fluid_blocks:
        holder = None
        for _, i in containers:
            lo, hi = case.walls[i].container_bounds(dim)
            if all(b.min[a] >= lo[a] - tol and b.max[a] <= hi[a] + tol for a in range(dim)):
                holder = i
                break
        if holder is None:
            if case.domain is None:
                return True
            holder = -1
        held.setdefault(holder, []).append(b)
    for i, members in held.items():
        if i >= 0:
            w = case.walls[i]
            if w.open_to_air(sorted(periodic)):
                return True
            lo, hi = w.container_bounds(dim)
        else:
            lo, hi = list(case.domain.min), list(case.domain.max)
            for a in range(dim):
                if a in periodic:
                    continue
                normals = set()
                for w in case.walls:
                    side = w.domain_bound(a, lo, hi, case.domain, tol, dim)
                    if side is not None:
                        normals.add(side)
                if normals != {-1, 1}:
                    return True
        filled = sum(_volume(m.min, m.max) for m in members)
        if filled < _volume(lo, hi) * (1 - 1e-6):
            return True
    return False


def _warnings(loaded: LoadedCase, derived) -> list[str]:
    case = loaded.case
    out = []
    if derived.mach > MACH_LIMIT:
        c_needed = derived.reference_velocity / MACH_LIMIT
        out.append(
            loaded.problem(
                ("equation_of_state", "sound_speed"),
                f"Mach number U/c = {derived.mach:.3g} is above {MACH_LIMIT} (U = {_g(derived.reference_velocity)} m/s "
                f"from {derived.reference_velocity_source}); expect density errors of about Ma^2 = "
                f"{100 * derived.mach ** 2:.2g}%; raise the sound speed to at least {_ceil_sig(c_needed):g} m/s for 1%",
                case.equation_of_state.sound_speed,
            )
        )
    for i, w, speed in _moving_blocks(case):
        mach = speed / case.equation_of_state.sound_speed
        if MACH_LIMIT < mach < 1:
            out.append(loaded.problem(
                ("walls", i, "motion", "velocity"),
                f"the wall moves at Mach {mach:.3g} ({_g(speed)} m/s), above {MACH_LIMIT}: expect density errors "
                f"of about Ma^2 = {100 * mach ** 2:.2g}% beside it; raise equation_of_state.sound_speed to at least "
                f"{_ceil_sig(speed / MACH_LIMIT):g} m/s for 1%",
                w.motion.velocity))
        if w.motion.start >= case.time.end:
            out.append(loaded.problem(
                ("walls", i, "motion", "start"),
                f"the motion starts at {_g(w.motion.start)} s, not before time.end = {_g(case.time.end)} s: the "
                f"wall never moves", w.motion.start))
    if case.time.viscosity == "implicit" and solvent_kinematic_viscosity(case.fluid) <= 0.0:
        out.append(loaded.problem(
            ("time", "viscosity"),
            "implicit viscosity asked for a fluid without solvent viscosity: there is nothing to solve, and the "
            "run steps as with viscosity: explicit", case.time.viscosity))
    eos = case.equation_of_state
    if eos.form == "quadratic" and has_free_surface(case):
        pb = eos.sound_speed**2 * case.fluid.density / 2
        out.append(
            loaded.problem(
                ("equation_of_state", "form"),
                f"the quadratic equation of state carries a background pressure c^2 rho0/2 = {_g(pb)} Pa that "
                f"pushes free surfaces apart, and this case has a free surface; use form: linear or form: tait",
                eos.form,
            )
        )
    model = model_of(case.fluid)
    if eos.form == "quadratic" and getattr(model, "NORMAL_STRESS_ACROSS_SHEAR", False):
        out.append(
            loaded.problem(
                ("equation_of_state", "form"),
                "with the quadratic equation of state p / rho^2 is the same for every particle, so the pressure "
                f"cannot balance the {model.TITLE} model's normal-stress differences: a start-up channel flow "
                f"came out 6 % off with it (XPP; Giesekus 5.6 %) and 0.9 % with form: linear (docs/validation.md); "
                f"use form: linear or form: tait",
                eos.form,
            )
        )
    sch = case.scheme
    if sch.gradient != "tsph" and case.dimension == 3 and sch.particle_shifting.form == "none" \
            and has_free_surface(case):
        out.append(
            loaded.problem(
                ("scheme", "gradient"),
                f"{sch.gradient} in 3D with a free surface and no particle shifting: csph's 3D stretching drop went "
                f"unstable this way near t = 0.005 s (docs/validation.md); add scheme.particle_shifting: "
                f"{{form: fickian}}",
                sch.gradient,
            )
        )
    if sch.viscous_form == "morris" and has_free_surface(case):
        solvent = case.fluid.solvent_ratio if case.fluid.model != "newtonian" else 1.0
        re_solvent = derived.reynolds / solvent if solvent else math.inf  # UCM: no solvent, no Morris term
        if re_solvent < MORRIS_FREE_SURFACE_RE:
            out.append(
                loaded.problem(
                    ("scheme", "viscous_form"),
                    f"the Laplacian (morris) viscosity treats a free surface as one of zero normal velocity "
                    f"gradient, not zero traction, and this case has a free surface at a solvent Reynolds number "
                    f"of {re_solvent:.3g}, below {MORRIS_FREE_SURFACE_RE:g}, where that traction shapes the flow: it "
                    f"stiffens jets and sheets against bending, so a plane jet at Re = 0.4 that folds with the stress "
                    f"form stayed straight (docs/method.md); use scheme.viscous_form: split (Morris's damping with "
                    f"the stress form's free surface) or stress",
                    sch.viscous_form,
                )
            )
    if derived.body_force_magnitude == 0:
        for j, b in enumerate(case.fluid_blocks):
            if b.hydrostatic:
                out.append(
                    loaded.problem(
                        ("fluid_blocks", j, "hydrostatic"),
                        "a hydrostatic start needs a body force; without body_force it does nothing",
                        True,
                    )
                )
    return out


def _size_errors(loaded: LoadedCase) -> list[str]:
    """A case that cannot fit in this machine's memory (usually coordinates in mm read as m, or a
    spacing in m read as mm) is refused before the builder tries to allocate it."""
    import math
    import os

    from csph.case.derived import BYTES_PER_PARTICLE

    try:
        memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return []
    try:
        fluid, wall = estimated_particles(loaded.case)
    except (OverflowError, ZeroDivisionError):
        fluid = wall = float("inf")
    needed = (fluid + wall) * BYTES_PER_PARTICLE
    if needed <= memory:
        return []
    need = (f"about {fluid + wall:.3g} particles ({fluid:.3g} fluid, {wall:.3g} wall)"
            f" at particles.spacing = {loaded.case.particles.spacing!r} m, about {needed / 2**30:.3g} GiB,"
            if math.isfinite(needed) else
            f"more particles than can be counted at particles.spacing = {loaded.case.particles.spacing!r} m,")
    return [f"{loaded.name}: particles.spacing: the case needs {need} more than this machine's "
            f"{memory / 2**30:.3g} GiB of memory; check that the coordinates and the spacing are in metres, or "
            f"coarsen the spacing."]


def check_case(loaded: LoadedCase) -> tuple[list[str], list[str]]:
    """(errors, warnings) of a loaded case; errors mean the case must not run."""
    errors = _dimension_errors(loaded)
    if errors:
        return errors, []  # geometry needs consistent vectors
    errors += _fluid_errors(loaded)
    errors += _drop_errors(loaded)
    errors += _periodic_errors(loaded)
    errors += _geometry_errors(loaded)
    errors += _inlet_errors(loaded)
    errors += _block_errors(loaded)
    if not errors:
        errors += _size_errors(loaded)
    if not loaded.case.fluid_blocks and not loaded.case.inlets:
        return errors, []
    try:
        derived = derive(loaded.case)
        errors += _time_step_errors(loaded, derived)
        errors += _step_count_errors(loaded, derived)
        return errors, _warnings(loaded, derived)
    except (OverflowError, ZeroDivisionError) as e:
        c = loaded.case
        errors.append(
            f"{loaded.name}: the case's numbers are out of the range csph can compute with ({e}): "
            f"particles.spacing = {c.particles.spacing!r}, equation_of_state.sound_speed = "
            f"{c.equation_of_state.sound_speed!r}, fluid.kinematic_viscosity = {c.fluid.kinematic_viscosity!r}, "
            f"time.end = {c.time.end!r}; give values in SI units of a physical scale."
        )
        return errors, []


def holds_fluid_volume(case: Case) -> bool:
    """Whether each step scales the fluid's densities so that its volume sum m / rho keeps its initial value
    (scheme.fluid_volume; auto: where the fluid is confined: no free surface and no moving wall)."""
    mode = case.scheme.fluid_volume
    if mode != "auto":
        return mode == "held"
    return next(_moving_blocks(case), None) is None and not has_free_surface(case)


def shifting_detects_surfaces(case: Case) -> bool:
    """Whether particle shifting leaves particles with a truncated support unshifted, as at a free surface
    (scheme.particle_shifting.free_surface; auto: where the case has a free surface)."""
    mode = case.scheme.particle_shifting.free_surface
    return mode == "divergence" or (mode == "auto" and has_free_surface(case))
