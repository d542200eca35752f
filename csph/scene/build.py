"""Turn a validated Case into initial particle arrays: fluid lattices and virtual wall particles."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from csph.case.schema import (
    Case,
    LinearVelocity,
    RotationVelocity,
    TaylorGreenVelocity,
    UniformVelocity,
)
from csph.scene.stl import stl_surfaces
from csph.scene.inlets import cut_wall_holes, inlet_geometry, reservoir_particles
from csph.scene.mirror import mirror_offsets
from csph.scene.curved import annulus_rings
from csph.scene.region import describe_cavity, describe_wall, enclosed, in_cavity, solid_side
from csph.scene.walls import Region, wall_geometries
from csph.case.derived import counts_by_kind, inlet_peak_speed, motion_displacement, motion_velocity, wall_layer_count
from csph.errors import CaseError
from csph.physics.eos_inverse import EOS_CODES, density_of_pressure, hydrostatic_density, rest_pressure
from csph.sph.kinds import FLUID, RESERVE, WALL

AXES = "xyz"


@dataclass
class Scene:
    """Initial particles, in the order they will get their global ids."""

    position: np.ndarray  # (n, dim) [m]
    velocity: np.ndarray  # (n, dim) [m/s]
    density: np.ndarray  # (n,) [kg/m^3]
    mass: np.ndarray  # (n,) [kg]
    kind: np.ndarray  # (n,) int8: csph.sph.kinds
    lower: np.ndarray  # (dim,) lower corner of the search region [m]
    upper: np.ndarray  # (dim,) upper corner [m]
    periodic: np.ndarray  # (dim,) bool
    notes: list[str]
    inlet: np.ndarray | None = None  # (n,) int16: the inlet a reserve particle belongs to, -1 for the rest
    inlet_geometries: list | None = None  # csph.scene.inlets.InletGeometry per case.inlets entry
    surfaces: dict | None = None  # the STL walls' checked surfaces (csph.scene.stl.Surface) by wall index
    # (n,) int16: the moving wall (index into `motions`) a wall particle belongs to, -1 for the rest;
    # None when no wall moves
    wall_motion: np.ndarray | None = None
    motions: list | None = None  # the WallMotion of each moving wall, in the order wall_motion numbers them
    # (n, dim): each wall particle's offset to its mirror point (wall_particles.treatment: mirror), else None
    mirror_offset: np.ndarray | None = None
    free_slip: np.ndarray | None = None  # (n,) int8: 1 for a free-slip wall's particles (mirror walls)

    def __post_init__(self):
        self.counts = counts_by_kind(self.kind)

    def release_particles(self) -> None:
        """Drop the per-particle arrays once the run's state and measures are set up: the state holds
        them (its own share under MPI), and a second copy would double the memory of set-up."""
        for name in ("position", "velocity", "density", "mass", "kind", "inlet", "wall_motion", "mirror_offset", "free_slip"):
            setattr(self, name, None)


def _lattice_1d(lo: float, hi: float, step: float) -> np.ndarray:
    n = max(1, int(round((hi - lo) / step)))
    return lo + (np.arange(n) + 0.5) * step


def _grid(axes_points: list[np.ndarray]) -> np.ndarray:
    mesh = np.meshgrid(*axes_points, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


# lattice points generated at a time: a block is produced in slabs along its outermost lattice axis, so
# that a rank building its share of a large scene never holds a whole block
CHUNK_POINTS = 1_000_000


def _slabs(outer: np.ndarray, inner_count: int):
    """Consecutive runs of the outermost axis' points, each run with about CHUNK_POINTS points in all."""
    step = max(1, CHUNK_POINTS // max(inner_count, 1))
    for start in range(0, len(outer), step):
        yield outer[start: start + step]


def _grid_chunks(axes_points: list[np.ndarray]):
    """The points of `_grid(axes_points)`, in its order, in slabs along the first axis."""
    inner = int(np.prod([len(x) for x in axes_points[1:]]))
    for outer in _slabs(axes_points[0], inner):
        yield _grid([outer] + axes_points[1:])


def _cylinder_block_chunks(case: Case, block):
    """Lattice points of a cylinder block in lattice order, in chunks, each with the volume its points
    carry (None: the lattice cell)."""
    dim = case.dimension
    d0 = case.particles.spacing
    lo = np.asarray(block.min, dtype=float)
    hi = np.asarray(block.max, dtype=float)
    axis = "xyz".index(block.axis) if dim == 3 else None
    cross = [a for a in range(dim) if a != axis]
    centre = 0.5 * (lo + hi)
    radius = 0.5 * (hi[cross[0]] - lo[cross[0]])
    if block.lattice == "rings":
        r, th, area = annulus_rings(radius, block.inner_radius, d0, d0)
        plane = np.stack([r * np.cos(th), r * np.sin(th)], axis=1)
        if dim == 2:
            yield centre + plane, area
            return
        for along in _slabs(_lattice_1d(lo[axis], hi[axis], d0), len(plane)):
            pos = np.empty((len(along) * len(plane), 3))
            pos[:, axis] = np.repeat(along, len(plane))
            for k, a in enumerate(cross):
                pos[:, a] = np.tile(centre[a] + plane[:, k], len(along))
            yield pos, np.tile(area, len(along)) * d0
        return
    for pos in _grid_chunks([_lattice_1d(lo[a], hi[a], d0) for a in range(dim)]):
        rr = np.sqrt(((pos[:, cross] - centre[cross]) ** 2).sum(axis=1))
        yield pos[(rr <= radius) & (rr >= block.inner_radius)], None


def _block_chunks(case: Case, block, notes: list[str]):
    """The block's lattice points in lattice order, in chunks of about CHUNK_POINTS: (positions, volume
    of each or None for the lattice cell)."""
    if block.type == "cylinder":
        yield from _cylinder_block_chunks(case, block)
        return
    dim = case.dimension
    d0 = case.particles.spacing
    axes = []
    for a in range(dim):
        pts = _lattice_1d(block.min[a], block.max[a], d0)
        width = block.max[a] - block.min[a]
        if abs(len(pts) * d0 - width) > 1e-6 * max(width, d0):
            notes.append(
                f"fluid block {AXES[a]}-extent {width:.6g} m is not a multiple of the spacing {d0:.6g} m; "
                f"it holds {len(pts)} particles ({len(pts) * d0:.6g} m)"
            )
        axes.append(pts)
    lo = np.asarray(block.min, dtype=float)
    hi = np.asarray(block.max, dtype=float)
    centre = 0.5 * (lo + hi)
    semi_axes = 0.5 * (hi - lo)
    for pos in _grid_chunks(axes):
        if block.type == "ellipsoid":
            pos = pos[(((pos - centre) / semi_axes) ** 2).sum(axis=1) <= 1.0]
        yield pos, None


def _block_fields(case: Case, block, pos: np.ndarray, volume):
    """Velocity, density and mass of a block's lattice points `pos` (each a function of its position
    alone, so a block may be produced in chunks); `volume`: each point's volume, None for d0^dim."""
    dim = case.dimension
    d0 = case.particles.spacing
    lo = np.asarray(block.min, dtype=float)
    hi = np.asarray(block.max, dtype=float)
    centre = 0.5 * (lo + hi)
    semi_axes = 0.5 * (hi - lo)
    vel = np.zeros_like(pos)
    v = block.velocity
    if isinstance(v, UniformVelocity):
        vel[:] = np.asarray(v.value, dtype=float)
    elif isinstance(v, LinearVelocity):
        grad = np.asarray(v.gradient, dtype=float)
        origin = np.zeros(dim) if v.origin is None else np.asarray(v.origin, dtype=float)
        base = np.zeros(dim) if v.value is None else np.asarray(v.value, dtype=float)
        vel[:] = base + (pos - origin) @ grad.T
    elif isinstance(v, TaylorGreenVelocity):
        lo, hi = _domain_bounds(case)
        k = 2.0 * math.pi / (hi[0] - lo[0])
        x, y = pos[:, 0] - lo[0], pos[:, 1] - lo[1]
        vel[:, 0] = v.amplitude * np.sin(k * x) * np.cos(k * y)
        vel[:, 1] = -v.amplitude * np.cos(k * x) * np.sin(k * y)
    elif isinstance(v, RotationVelocity):
        rel = pos - np.asarray(v.centre, dtype=float)
        if dim == 2:
            omega = float(v.angular_velocity)
            vel[:, 0] = -omega * rel[:, 1]
            vel[:, 1] = omega * rel[:, 0]
            r_axis2 = (rel**2).sum(axis=1)
            omega2 = omega * omega
        else:
            omega_vec = np.asarray(v.angular_velocity, dtype=float)
            vel[:] = np.cross(omega_vec, rel)
            omega2 = float(omega_vec @ omega_vec)
            along = rel @ omega_vec / np.sqrt(omega2) if omega2 > 0 else np.zeros(len(rel))
            r_axis2 = (rel**2).sum(axis=1) - along**2
    rho0 = case.fluid.density
    density = np.full(len(pos), rho0)
    eos = case.equation_of_state
    code = EOS_CODES[eos.form]
    if isinstance(v, TaylorGreenVelocity):
        # the vortex's own pressure p = rho U^2 / 4 (cos 2kx + cos 2ky), so no acoustic wave starts
        p = _rest_pressure(case) + rho0 * v.amplitude**2 / 4 * (np.cos(2 * k * x) + np.cos(2 * k * y))
        density = density_of_pressure(code, p, rho0, eos.sound_speed, eos.background_pressure, eos.tait_exponent)
    if isinstance(v, RotationVelocity):
        # the centrifugal pressure that balances rigid rotation: dp/dr = rho0 Omega^2 r
        p = _rest_pressure(case) + 0.5 * rho0 * omega2 * r_axis2
        density = density_of_pressure(code, p, rho0, eos.sound_speed, eos.background_pressure, eos.tait_exponent)
    if block.drop_pressure:
        # u_i = A_i (x_i - c_i): Du_i/dt = (dA_i/dt + A_i^2) x_i = Lam x_i / a_i^2 keeps the drop an ellipsoid
        rates = np.diag(np.asarray(v.gradient, dtype=float))
        lam = float((rates**2).sum() / (semi_axes**-2.0).sum())
        p = _rest_pressure(case) + 0.5 * rho0 * lam * np.maximum(1.0 - (((pos - centre) / semi_axes) ** 2).sum(axis=1), 0.0)
        density = density_of_pressure(code, p, rho0, eos.sound_speed, eos.background_pressure, eos.tait_exponent)
    if block.hydrostatic:
        g = _body_force(case)
        gnorm = float(np.linalg.norm(g))
        if gnorm > 0:
            up = -g / gnorm
            height = pos @ up
            surface = block.surface if block.surface is not None else _lattice_top(case, block, up)
            density = hydrostatic_density(code, np.maximum(surface - height, 0.0), gnorm, rho0, eos.sound_speed,
                                          eos.tait_exponent)
    # every particle carries the mass of its lattice cell at the reference density; a dynamic start
    # pressure (Taylor-Green, a drop) sets only the density: masses from it would advect a frozen copy
    # of that pressure field with the particles. A hydrostatic start is static, and its particles take
    # the mass of their cell at the hydrostatic density, so that V = m / rho = d0^dim and the discrete
    # pressure gradient balances gravity (with uniform masses the lattice is 1 % out of balance at the
    # bottom of a 0.5 m tank and the start rings: docs/method.md)
    # ring lattices carry each particle's share of its ring's area instead of d0^dim
    cell = np.full(len(pos), d0**dim) if volume is None else volume
    mass = rho0 * cell
    if block.hydrostatic:
        mass = density * cell
    return vel, density, mass


def _lattice_top(case: Case, block, up: np.ndarray) -> float:
    """The highest corner, along `up`, of the cells the block's lattice fills: the fluid's free surface at
    the start. A block whose extent is not a whole number of spacings holds round(extent / d0) cells, so
    its lattice's top differs from the block's by up to d0/2; a hydrostatic pressure measured from the
    block's top would then not balance the column that is there, and the start would ring."""
    d0 = case.particles.spacing
    lo = np.asarray(block.min, dtype=float)
    hi = np.asarray(block.max, dtype=float)
    top = hi.copy()
    filled_axes = range(case.dimension)
    if block.type == "cylinder" and block.lattice == "rings":
        # the rings fill the circle itself; only the 3D cylinder's axis is a lattice of d0 cells
        filled_axes = ["xyz".index(block.axis)] if case.dimension == 3 else []
    for a in filled_axes:
        top[a] = lo[a] + len(_lattice_1d(lo[a], hi[a], d0)) * d0
    corners = _grid([np.array([lo[a], top[a]]) for a in range(case.dimension)])
    return float((corners @ up).max())


def _rest_pressure(case: Case) -> float:
    eos = case.equation_of_state
    return rest_pressure(EOS_CODES[eos.form], case.fluid.density, eos.sound_speed,
                         eos.background_pressure, eos.tait_exponent)


def _body_force(case: Case) -> np.ndarray:
    if case.body_force is None:
        return np.zeros(case.dimension)
    return np.asarray(case.body_force, dtype=float)


def _periodic(case: Case) -> np.ndarray:
    if case.domain is None or case.domain.periodic is None:
        return np.zeros(case.dimension, dtype=bool)
    return np.asarray(case.domain.periodic, dtype=bool)


def _domain_bounds(case: Case, surfaces: dict | None = None, geometries: list | None = None):
    """Domain box if given, else the bounding box of walls, fluid blocks and inlets (`surfaces`: the STL
    walls' by wall index, read when not given; `geometries`: the walls', csph.scene.walls)."""
    if case.domain is not None:
        return np.asarray(case.domain.min, float), np.asarray(case.domain.max, float)
    lows, highs = [], []
    for b in case.fluid_blocks:
        lows.append(b.min)
        highs.append(b.max)
    if geometries is None:
        geometries = wall_geometries(case, surfaces)
    for g in geometries:
        lo, hi = g.bounds()
        lows.append(lo)
        highs.append(hi)
    for inlet in case.inlets:
        lows.append(inlet.centre)
        highs.append(inlet.centre)
    return np.min(np.asarray(lows, float), axis=0), np.max(np.asarray(highs, float), axis=0)


def _containment(case: Case, geometries: list):
    """Per axis, the bounds (-inf, inf where none) that walls put on where the fluid can go: the union of
    what the walls hold fluid in (boxes, round containers, STL moulds), cut by each bound a wall sets on
    every point (planes). Obstacles (fluid outside) bound nothing."""
    dim = case.dimension
    boxes = [held for held in (g.holds() for g in geometries) if held is not None]
    if boxes:
        lo = np.min([b[0] for b in boxes], axis=0).astype(float)
        hi = np.max([b[1] for b in boxes], axis=0).astype(float)
    else:
        lo = np.full(dim, -np.inf)
        hi = np.full(dim, np.inf)
    for g in geometries:
        g.clip(lo, hi)
    return lo, hi


def _inlet_placement(case: Case, k: int, g, region: tuple, check_direction: bool = True) -> list[str]:
    """Errors for inlet k (geometry g) whose exit is not in the cavity the walls enclose, or on its surface
    within d0/2 (csph.scene.region), or whose inflow does not enter it: the point 2 d0 downstream of the
    exit's centre must be in the cavity and at least d0/2 clear of its walls. `region`: (lower, upper,
    periodic, surfaces)."""
    if not case.walls and case.domain is None:
        return []
    d0 = case.particles.spacing
    tol = 0.5 * d0
    centre = g.centre[None, :]
    where = "[" + ", ".join(f"{x:.6g}" for x in g.centre) + "]"
    direction = "[" + ", ".join(f"{x:.6g}" for x in case.inlets[k].direction) + "]"
    if not enclosed(case, centre, tol, *region)[0]:
        return [f"inlets.{k}.centre: the inlet's exit at {where} lies outside the container, "
                f"{describe_cavity(case)}, so the fluid it brings would never fill it; move inlets.{k}.centre "
                f"inside the container or onto its surface (an open face, or a wall, where the inlet cuts its "
                f"opening), inlets.{k}.direction pointing in"]
    solid = [i for i in range(len(case.walls)) if solid_side(case, i, centre, tol, *region)[0]]
    if solid:
        return [f"inlets.{k}.centre: the inlet's exit at {where} lies on the solid side of "
                f"{describe_wall(case, solid[0])}, not in the cavity; move inlets.{k}.centre into the cavity or "
                f"onto its boundary, inlets.{k}.direction pointing in"]
    if not check_direction:
        return []
    ahead = centre + 2.0 * d0 * g.normal[None, :]
    if not in_cavity(case, ahead, tol, *region)[0]:
        return [f"inlets.{k}.direction: the inflow direction {direction} points out of the container, "
                f"{describe_cavity(case)}, from the exit at {where}: the fluid would leave it at once; point "
                f"inlets.{k}.direction into the container"]
    if not in_cavity(case, ahead, -tol, *region)[0]:
        return [f"inlets.{k}.direction: the inflow direction {direction} runs along the surface of the "
                f"container, {describe_cavity(case)}, that the exit at {where} lies on, with little or no "
                f"component into it, so the exit plane (normal to the direction) stands across that surface; "
                f"point inlets.{k}.direction into the container, e.g. along its inward normal there"]
    return []


def build_scene(case: Case, share=None) -> Scene:
    """Particles of the case: fluid blocks first, then walls, then inlet reserves, each in lattice order;
    a particle's global id is its index in that order (`scene.ids`).

    `share`: None for every particle, or a function (position, kind, ids) -> bool mask of the rows to
    keep. Under MPI each rank keeps its own (csph.parallel.mpi), so it holds its share of the fluid and
    one chunk of a block at a time, never the whole scene. Everything else (the ids, `counts`, the
    notes and the search region) is the whole scene's either way."""
    dim = case.dimension
    d0 = case.particles.spacing
    h = case.particles.smoothing_ratio * d0
    notes: list[str] = []
    periodic = _periodic(case)
    surfaces = stl_surfaces(case)  # each STL file read and checked once
    walls = wall_geometries(case, surfaces)
    dom_lo, dom_hi = _domain_bounds(case, surfaces, walls)
    region = Region(dom_lo, dom_hi, periodic)
    # the extent of every particle, kept or not: the search region must be the same on every rank
    extent_lo, extent_hi = np.full(dim, np.inf), np.full(dim, -np.inf)

    def extend(points):
        if len(points):
            np.minimum(extent_lo, points.min(axis=0), out=extent_lo)
            np.maximum(extent_hi, points.max(axis=0), out=extent_hi)

    layers = wall_layer_count(case)
    shaped = [g for g in walls if g.cuts_fluid]
    fluid_rows: list[tuple] = []  # (position, velocity, density, mass, ids) of the kept chunks
    n_fluid = 0
    overlaps = []  # fluid blocks reaching into a block wall, or cut away whole: errors
    for j, block in enumerate(case.fluid_blocks):
        lattice = kept_in_block = 0
        in_solid_block = {g.index: 0 for g in shaped if g.overlap_is_error}
        for pos, volume in _block_chunks(case, block, notes):
            lattice += len(pos)
            if shaped:
                # fluid lattice points on the solid side of a curved or STL wall (or nearer than d0/2 to a
                # curved one) are left out; inside a block wall (or nearer than d0/2 to it), they are an error
                inside = np.ones(len(pos), dtype=bool)
                for g in shaped:
                    clear = g.clear(pos, region)
                    if g.overlap_is_error:
                        in_solid_block[g.index] += int(np.count_nonzero(~clear))
                    inside &= clear
                pos = pos[inside]
                volume = volume[inside] if volume is not None else None
            extend(pos)
            ids = n_fluid + kept_in_block + np.arange(len(pos), dtype=np.int64)
            kept_in_block += len(pos)
            mine = slice(None) if share is None else share(pos, np.full(len(pos), FLUID, np.int8), ids)
            pos, ids = pos[mine], ids[mine]
            volume = volume[mine] if volume is not None else None
            fluid_rows.append((pos, *_block_fields(case, block, pos, volume), ids))
        for i, count in in_solid_block.items():
            if count:
                overlaps.append(walls[i].overlap_error(j, count, lattice))
        dropped = lattice - kept_in_block
        if dropped:
            notes.append(
                f"fluid block {j}: {dropped} of its {lattice} lattice points lie on the solid side of a "
                f"curved or STL wall (or nearer than d0/2 to a curved one) and were left out"
            )
            if not kept_in_block and not any(in_solid_block.values()):
                overlaps.append(
                    f"fluid_blocks.{j}: every one of its {lattice} lattice points lies on the solid side of a "
                    f"curved or STL wall, or nearer than d0/2 = {0.5 * d0:.4g} m to a curved one "
                    f"({', '.join(f'walls.{g.index}' for g in shaped if not g.overlap_is_error)}); move the block "
                    f"to the fluid side of the walls"
                )
        n_fluid += kept_in_block
    if overlaps:
        raise CaseError(overlaps)
    if fluid_rows:
        fluid_pos, fluid_vel, fluid_rho, fluid_mass, fluid_ids = (np.concatenate(c) for c in zip(*fluid_rows))
    else:
        fluid_pos, fluid_vel = np.zeros((0, dim)), np.zeros((0, dim))
        fluid_rho, fluid_mass, fluid_ids = np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.int64)
    del fluid_rows

    # plane walls span the domain along their tangential axes (periodic or not)
    wall_pos_list, wall_mass_list, wall_motion_list, wall_owner_list = [], [], [], []
    motions = []
    for k, g in enumerate(walls):
        wp, vol = g.particles(layers, region)
        wall_owner_list.append(np.full(len(wp), k, dtype=np.int32))
        wall_pos_list.append(wp)
        wall_mass_list.append(case.fluid.density * np.broadcast_to(vol, (len(wp),)))
        moving = -1
        if g.motion is not None:
            moving = len(motions)
            motions.append(g.motion)
        wall_motion_list.append(np.full(len(wp), moving, dtype=np.int16))
    wall_pos = np.concatenate(wall_pos_list) if wall_pos_list else np.zeros((0, dim))
    wall_mass = np.concatenate(wall_mass_list) if wall_mass_list else np.zeros(0)
    wall_motion = np.concatenate(wall_motion_list) if wall_motion_list else np.zeros(0, dtype=np.int16)
    wall_owner = np.concatenate(wall_owner_list) if wall_owner_list else np.zeros(0, dtype=np.int32)
    if len(wall_pos):
        # walls meeting at an edge may place particles at one spot; keep one of each (a static wall's
        # before a moving one's: sort the moving ones last)
        key = np.round(wall_pos / (1e-6 * d0)).astype(np.int64)
        by_motion = np.argsort(wall_motion >= 0, kind="stable")
        _, first = np.unique(key[by_motion], axis=0, return_index=True)
        keep = np.sort(by_motion[first])
        if len(keep) < len(wall_pos):
            wall_pos, wall_mass, wall_motion, wall_owner = wall_pos[keep], wall_mass[keep], wall_motion[keep], wall_owner[keep]

    geometries = [inlet_geometry(case, inlet) for inlet in case.inlets]
    if geometries and len(wall_pos):
        keep = cut_wall_holes(wall_pos, geometries, d0, layers * case.wall_particles.spacing_across * d0)
        if not keep.all():
            notes.append(f"inlets cut {int((~keep).sum())} wall particles out of the walls they sit in")
            wall_pos, wall_mass, wall_motion, wall_owner = wall_pos[keep], wall_mass[keep], wall_motion[keep], wall_owner[keep]
    problems = []
    for k, g in enumerate(geometries):
        # the opening must not face a wall: no wall particle in front of the exit within 2 d0
        facing = False
        if len(wall_pos):
            s_wall = g.signed_distance(wall_pos)
            blocking = (s_wall > 0) & (s_wall < 2.0 * d0) & g.in_footprint(wall_pos, -0.5 * d0)
            if blocking.any():
                facing = True
                problems.append(
                    f"inlets.{k}: the inlet faces a wall: {int(blocking.sum())} wall particles lie less than 2 d0 "
                    f"in front of its exit; point inlets.{k}.direction into the cavity, or move inlets.{k}.centre "
                    f"onto the wall's inner surface")
        # and must open into the cavity, pointing into it
        problems += _inlet_placement(case, k, g, (dom_lo, dom_hi, periodic, surfaces), check_direction=not facing)
    if problems:
        raise CaseError(problems)
    reserve_pos, reserve_vel, reserve_mass, reserve_inlet = reservoir_particles(case, geometries)
    counts = {"fluid": n_fluid, "wall": len(wall_pos), "inlet_reserve": len(reserve_pos)}
    extend(wall_pos)
    extend(reserve_pos)
    # the search region: from every particle's extent (below), and each moving wall's sweep from its
    # particles, all of them on every rank
    swept_extent = []
    for k, motion in enumerate(motions):
        swept = wall_pos[wall_motion == k]
        if len(swept):
            shift = motion_displacement(motion, 0.0, case.time.end)
            swept_extent += [swept.min(axis=0)[None, :] + shift, swept.max(axis=0)[None, :] + shift]
    wall_ids = n_fluid + np.arange(len(wall_pos), dtype=np.int64)
    reserve_ids = n_fluid + len(wall_pos) + np.arange(len(reserve_pos), dtype=np.int64)
    wall_mirror = (mirror_offsets(walls, wall_owner, wall_pos, region, d0)
                   if case.wall_particles.treatment == "mirror" else None)
    # walls.N.slip: free_slip, per particle (mirror walls only; csph.case.checks)
    free_slip = np.array([w.slip == "free_slip" for w in case.walls] + [False], dtype=np.int8)
    wall_free_slip = free_slip[wall_owner]
    if share is not None:
        mine = share(wall_pos, np.full(len(wall_pos), WALL, np.int8), wall_ids)
        wall_pos, wall_mass, wall_motion, wall_ids = wall_pos[mine], wall_mass[mine], wall_motion[mine], wall_ids[mine]
        if wall_mirror is not None:
            wall_mirror, wall_free_slip = wall_mirror[mine], wall_free_slip[mine]
        mine = share(reserve_pos, np.full(len(reserve_pos), RESERVE, np.int8), reserve_ids)
        reserve_pos, reserve_vel, reserve_mass, reserve_inlet, reserve_ids = (
            reserve_pos[mine], reserve_vel[mine], reserve_mass[mine], reserve_inlet[mine], reserve_ids[mine])

    position = np.concatenate([fluid_pos, wall_pos, reserve_pos])
    wall_vel = np.zeros_like(wall_pos)
    for k, motion in enumerate(motions):
        wall_vel[wall_motion == k] = motion_velocity(motion, 0.0)
    velocity = np.concatenate([fluid_vel, wall_vel, reserve_vel])
    density = np.concatenate([fluid_rho, np.full(len(wall_pos) + len(reserve_pos), case.fluid.density)])
    mass = np.concatenate([fluid_mass, wall_mass, reserve_mass])
    kind = np.concatenate([np.full(len(fluid_pos), FLUID, np.int8), np.full(len(wall_pos), WALL, np.int8),
                           np.full(len(reserve_pos), RESERVE, np.int8)])
    inlet = None
    if geometries:
        inlet = np.concatenate([np.full(len(fluid_pos) + len(wall_pos), -1, np.int16), reserve_inlet])

    # search region: the domain along periodic axes; elsewhere the particles' box plus a margin, and
    # the reach of each inlet's jet by the end time (U t + g t^2 / 2 from its exit) as far as the walls let
    # it go (a jet into a 7 cm box would otherwise stretch the grid 1.4 m below its floor). Fluid that
    # overflows the walls by more than the margin is stopped by the left-domain check, whose message
    # names `domain` as the way to widen the region.
    support = 2.0 * h
    reach = [extent_lo[None, :], extent_hi[None, :]] if np.isfinite(extent_lo).all() else []
    t_end = case.time.end
    g = _body_force(case)
    contained_lo, contained_hi = _containment(case, walls)
    for spec, geo in zip(case.inlets, geometries):
        travel = inlet_peak_speed(spec, dim) * t_end
        jet_end = geo.centre + travel * geo.normal + 0.5 * g * t_end**2
        reach.append(np.clip(jet_end, contained_lo, contained_hi)[None, :])
    reach += swept_extent  # a moving wall sweeps from where it starts to where it is at the end time
    reach = np.concatenate(reach) if reach else np.zeros((0, dim))
    lower = np.empty(dim)
    upper = np.empty(dim)
    for a in range(dim):
        if periodic[a]:
            lower[a], upper[a] = dom_lo[a], dom_hi[a]
        else:
            lo = float(np.min(reach[:, a], initial=dom_lo[a]))
            hi = float(np.max(reach[:, a], initial=dom_hi[a]))
            margin = 0.25 * (hi - lo) + 2.0 * support
            lower[a], upper[a] = lo - margin, hi + margin
    motion_rows = None
    if motions:
        motion_rows = np.concatenate([np.full(len(fluid_pos), -1, np.int16), wall_motion,
                                      np.full(len(reserve_pos), -1, np.int16)])
    scene = Scene(position, velocity, density, mass, kind, lower, upper, periodic, notes, inlet,
                  geometries or None, surfaces, motion_rows, motions or None)
    scene.ids = np.concatenate([fluid_ids, wall_ids, reserve_ids])
    if wall_mirror is not None:
        # fluid and reserve rows have no mirror point: a zero offset stands in
        scene.mirror_offset = np.concatenate([np.zeros_like(fluid_pos), wall_mirror, np.zeros_like(reserve_pos)])
        scene.free_slip = np.concatenate([np.zeros(len(fluid_pos), np.int8), wall_free_slip,
                                          np.zeros(len(reserve_pos), np.int8)])
    scene.counts = counts
    scene.global_count = n_fluid + counts["wall"] + counts["inlet_reserve"]
    return scene
