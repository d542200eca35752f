"""Measures of a fill (diagnostics.csv; docs/output-format.md).

- lost_particles: fluid particles more than d0/2 on the solid side of a wall (beyond a closed box face
  or a plane wall, inside an obstacle or a block wall (where it is at the time), outside a round
  container or an STL mould), that is past the
  first layer of wall particles, or outside the search region; zero in a sound run, as walls must hold
  the fluid. (A particle pressed less than d0/2 into a wall by an impact is not lost: its wall layer
  still stands between it and the outside.)
- fill_fraction: the fluid's volume at rest density over the cavity's volume (box walls' inner
  volume, or the round containers', less the obstacles inside them).
- per inlet k, with s the distance from the exit along the inflow direction:
  inlet{k}_jet_length, the largest s of its jet (the front's distance from the nozzle; after the first
  impact it stays at the floor's distance); inlet{k}_excursion and inlet{k}_bend, the lateral offsets
  from the inlet's axis of the jet's centroid in its lowest slice (the contact point, where it meets
  the floor or the pile) and the largest over its slices (csph.analysis.fill.jet_column: the jet is
  the fluid near the axis moving downstream faster than a tenth of the inlet speed and than sideways,
  in slices one inlet width thick): 0 for a straight jet, about the coil radius for a coiling one;
  inlet{k}_front, the farthest fluid particle from the exit.
"""

from __future__ import annotations

import math

import numpy as np

from csph.case.derived import inlet_peak_speed, motion_displacement
from csph.case.schema import BlockWall, BoxWall, Case, CylinderWall, PlaneWall, StlWall
from csph.scene.curved import axial_radial
from csph.scene.stl import enclosed_volume, stl_fluid_side, stl_surfaces
from csph.sph.kinds import FLUID, WALL

AXES = "xyz"


def cavity_volume(case: Case, surfaces: dict | None = None) -> float | None:
    """Volume the fluid can fill [m^3; 2D m^2], or None when the walls do not enclose one; `surfaces`:
    the STL walls' surfaces by wall index (csph.scene.stl.stl_surfaces), read when not given."""
    dim = case.dimension
    boxes = [w for w in case.walls if isinstance(w, BoxWall)]
    rounds = [w for w in case.walls if isinstance(w, CylinderWall) and w.fluid == "inside"]
    moulds = [i for i, w in enumerate(case.walls) if isinstance(w, StlWall) and w.fluid == "inside"]
    if moulds:
        surfaces = stl_surfaces(case) if surfaces is None else surfaces
        return sum(enclosed_volume(*surfaces[i]) for i in moulds)
    if boxes:
        total = sum(math.prod(hi - lo for lo, hi in zip(w.min, w.max)) for w in boxes)
    elif rounds:
        total = sum(math.pi * w.radius**2 * (w.height if dim == 3 else 1.0) for w in rounds)
    elif case.domain is not None:
        total = math.prod(hi - lo for lo, hi in zip(case.domain.min, case.domain.max))
    else:
        return None
    for w in case.walls:
        if isinstance(w, CylinderWall) and w.fluid == "outside":
            total -= math.pi * w.radius**2 * (w.height if dim == 3 else 1.0)
    return total


def lost_mask(case: Case, position: np.ndarray, kind: np.ndarray, lower, upper, periodic,
              surfaces: dict | None = None, time: float = 0.0) -> np.ndarray:
    """Fluid particles more than d0/2 on the solid side of some wall (`surfaces` as for cavity_volume)."""
    dim = case.dimension
    fluid = kind == FLUID
    lost = np.zeros(len(position), dtype=bool)
    x = position
    tol = 0.5 * case.particles.spacing
    if surfaces is None and any(isinstance(w, StlWall) for w in case.walls):
        surfaces = stl_surfaces(case)
    for i, w in enumerate(case.walls):
        if isinstance(w, BoxWall):
            for a in range(dim):
                inside_span = np.ones(len(x), dtype=bool)
                for b in range(dim):
                    if b != a:
                        inside_span &= (x[:, b] >= w.min[b]) & (x[:, b] <= w.max[b])
                if f"-{AXES[a]}" not in w.open:
                    lost |= inside_span & (x[:, a] < w.min[a] - tol)
                if f"+{AXES[a]}" not in w.open:
                    lost |= inside_span & (x[:, a] > w.max[a] + tol)
        elif isinstance(w, PlaneWall):
            a = int(np.argmax(np.abs(w.normal)))
            lost |= np.sign(w.normal[a]) * (x[:, a] - w.point[a]) < -tol
        elif isinstance(w, BlockWall):
            shift = motion_displacement(w.motion, 0.0, time) if w.motion is not None else np.zeros(dim)
            inside = np.ones(len(x), dtype=bool)
            for a in range(dim):
                lo, hi = w.min[a] + shift[a], w.max[a] + shift[a]
                if periodic[a]:
                    length = upper[a] - lower[a]
                    rel = np.mod(x[:, a] - (lo + tol), length)
                    inside &= rel < (hi - lo) - 2 * tol
                else:
                    inside &= (x[:, a] > lo + tol) & (x[:, a] < hi - tol)
            lost |= inside
        elif isinstance(w, StlWall):
            surface = surfaces[i]
            behind = fluid & ~stl_fluid_side(x, surface, w.fluid)
            # lost only if no point d0/2 away along an axis is on the fluid side either
            for k in np.flatnonzero(behind):
                probes = x[k] + tol * np.concatenate([np.eye(dim), -np.eye(dim)])
                if stl_fluid_side(probes, surface, w.fluid).any():
                    behind[k] = False
            lost |= behind
        else:
            z, r = axial_radial(x, w, dim, lower, upper, periodic)
            if w.fluid == "outside":
                span = np.ones(len(x), dtype=bool) if dim == 2 else (z > tol) & (z < w.height - tol)
                lost |= span & (r < w.radius - tol)
            else:
                # outside a container only within its span (fluid may sit above an open cup)
                span = np.ones(len(x), dtype=bool) if dim == 2 else (z >= 0.0) & (z <= w.height)
                lost |= span & (r > w.radius + tol)
                if dim == 3:
                    lost |= (r <= w.radius) & (((z < -tol) & ("base" not in w.open))
                                               | ((z > w.height + tol) & ("top" not in w.open)))
    return lost & fluid


def jet_column(x: np.ndarray, u: np.ndarray, s: np.ndarray, g, width: float, depth: float, speed: float):
    """(contact, bend): the lateral offsets from the inlet's axis of the jet's centroid in its lowest
    slice (the contact point) and the largest over its slices.

    x, u: the jet's fluid positions and velocities; s: their distances downstream of the exit. The jet
    is the fluid within four widths of the axis that moves downstream faster than a tenth of the inlet
    speed and faster than sideways: the pile or pool it lands in, which rests or spreads, is left out.
    Slices one width thick from the exit down to `depth` (the floor); the column ends at the first
    slice that holds no column: fewer than 3 such particles or a quarter of the most in a slice above
    (the falling front, or stray moving particles of the pile), or spread like a pool, not a column
    (RMS distance from the slice's centroid above 1.5 widths; a round jet's is 0.35 widths)."""
    down = u @ g.normal
    sideways = np.sqrt(np.maximum((u * u).sum(axis=1) - down * down, 0.0))
    keep = (s >= 0.0) & (s < depth) & (down > 0.1 * speed) & (down > sideways)
    if not keep.any():
        return 0.0, 0.0
    along = s[keep]
    lateral = x[keep] - g.centre - along[:, None] * g.normal
    near = (lateral * lateral).sum(axis=1) <= (4.0 * width) ** 2
    lateral, along = lateral[near], along[near]
    slot = np.floor(along / width).astype(np.int64)
    slices = int(depth // width) + 1
    count = np.bincount(slot, minlength=slices).astype(float)
    filled = np.maximum(count, 1.0)
    centroid = np.stack([np.bincount(slot, weights=lateral[:, a], minlength=slices)
                         for a in range(x.shape[1])], axis=1) / filled[:, None]
    square = np.bincount(slot, weights=(lateral * lateral).sum(axis=1), minlength=slices) / filled
    spread = np.sqrt(np.maximum(square - (centroid * centroid).sum(axis=1), 0.0))
    contact = bend = 0.0
    most = 0.0
    for i in range(slices):
        if count[i] < max(3.0, 0.25 * most) or spread[i] > 1.5 * width:
            break
        most = max(most, count[i])
        contact = float(np.sqrt(centroid[i] @ centroid[i]))
        bend = max(bend, contact)
    return contact, bend


class FillMeasures:
    """The fill measures of a run: what is fixed per run (floors, the cavity) is found once."""

    def __init__(self, case: Case, scene, comm=None):
        """`scene`: the run's scene; under MPI (`comm`) each rank's holds its share of the particles, and
        the floors are reduced over the ranks (every rank must construct the measures)."""
        self.case = case
        self.lower, self.upper, self.periodic = scene.lower, scene.upper, scene.periodic
        # the STL surfaces are read once per run, not at every diagnostics row
        self.surfaces = scene.surfaces if scene.surfaces is not None else stl_surfaces(case)
        self.cavity = cavity_volume(case, self.surfaces)
        self.geometries = scene.inlet_geometries or []
        self.speeds = [inlet_peak_speed(inlet, case.dimension) for inlet in case.inlets]
        self.floors = []
        wall = scene.position[scene.kind == WALL]
        for g in self.geometries:
            s = g.signed_distance(wall) if len(wall) else np.zeros(0)
            below = (s > 0) & g.in_footprint(wall, 0.0) if len(wall) else np.zeros(0, dtype=bool)
            self.floors.append(float(s[below].min()) if below.any() else math.inf)
        if comm is not None and comm.parallel and self.floors:
            self.floors = list(comm.min_values(self.floors))
        self.floors = [f if math.isfinite(f) else None for f in self.floors]

    def columns(self) -> list[tuple[str, str]]:
        cols = [("lost_particles", "1"), ("fill_fraction", "1")]
        for k in range(len(self.geometries)):
            cols += [(f"inlet{k}_jet_length", "m"), (f"inlet{k}_excursion", "m"), (f"inlet{k}_bend", "m"),
                     (f"inlet{k}_front", "m")]
        return cols

    def measure(self, state, outside: int, time: float = 0.0) -> dict:
        n = state.n_owned
        x = state.position[:n]
        kind = state.kind[:n]
        fluid = kind == FLUID
        row = {"lost_particles": int(lost_mask(self.case, x, kind, self.lower, self.upper, self.periodic,
                                               self.surfaces, time).sum())
               + int(outside)}
        volume = float(state.mass[:n][fluid].sum() / self.case.fluid.density)
        row["fill_fraction"] = volume / self.cavity if self.cavity else 0.0
        xf = x[fluid]
        uf = state.velocity[:n][fluid]
        # each fluid particle belongs to the jet whose axis is nearest (two jets side by side)
        owner = None
        if len(self.geometries) > 1 and len(xf):
            lateral = []
            for g in self.geometries:
                rel = xf - g.centre
                along = rel @ g.normal
                lateral.append(np.sqrt(np.maximum((rel * rel).sum(axis=1) - along * along, 0.0)))
            owner = np.argmin(np.stack(lateral), axis=0)
        for k, (g, inlet) in enumerate(zip(self.geometries, self.case.inlets)):
            length = excursion = bend = front = 0.0
            if len(xf):
                s = g.signed_distance(xf)
                near = g.in_footprint(xf, 4.0 * g.half_widths[0]) & (s > 0)
                length = float(s[near].max()) if near.any() else 0.0
                front = float(np.sqrt(((xf - g.centre) ** 2).sum(axis=1)).max())
                floor = self.floors[k]
                width = 2.0 * g.half_widths[0]
                depth = floor if floor is not None else (float(s.max()) if len(s) else 0.0)
                mine = owner == k if owner is not None else np.ones(len(xf), dtype=bool)
                excursion, bend = jet_column(xf[mine], uf[mine], s[mine], g, width, depth, self.speeds[k])
            row[f"inlet{k}_jet_length"] = length
            row[f"inlet{k}_excursion"] = excursion
            row[f"inlet{k}_bend"] = bend
            row[f"inlet{k}_front"] = front
        return row
