"""Measures of a fill (diagnostics.csv, `csph measure`; docs/output-format.md).

- lost_particles: fluid particles more than d0/2 on the solid side of a wall (beyond a closed box face
  or a plane wall, inside an obstacle (a cylinder, sphere or STL solid) or a block wall (where it is at the time), outside a round
  container or an STL mould), that is past the
  first layer of wall particles, or outside the search region; zero in a sound run, as walls must hold
  the fluid. (A particle pressed less than d0/2 into a wall by an impact is not lost: its wall layer
  still stands between it and the outside.)
- fill_fraction: the volume at rest density of the fluid in the cavity over the cavity's volume (the
  STL moulds', or else the box walls' inner volume, or else the round containers', less the obstacles'
  volume, cylinders' and spheres' with the fluid outside; csph.scene.region, csph.scene.walls). Fluid outside it does not count: the jet above an open top, fluid
  that left through an opening or was lost behind a wall.
- per inlet k, with s the distance from the exit along the inflow direction, of the inlet's jet (all the
  fluid with one inlet; with several, the fluid particles whose nearest inlet axis is this inlet's:
  nearest_inlet):
  inlet{k}_jet_length, the largest s of its jet within four radii of the axis (the front's distance
  from the nozzle; after the first impact it stays at the floor's distance); inlet{k}_excursion and inlet{k}_bend, the lateral offsets
  from the inlet's axis of the centroid of the jet's last section still falling (the contact point,
  where it meets the floor, the pile or a pool) and the largest over its sections
  (csph.analysis.fill.jet_rope: sections of the jet in the order it left the nozzle, one inlet width
  of released layers each, from the exit until one falls slower than a tenth of the inlet speed or
  reaches a slab across the axis where the fluid spreads wide, the pile's top or a pool): 0 for a
  straight jet, about the coil radius for a coiling one;
  inlet{k}_front, the distance of the jet's farthest particle from the exit's centre.
"""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from csph.case.derived import inlet_peak_speed
from csph.case.schema import Case
from csph.scene.region import behind_walls, cavity_walls, enclosed, solid_sides
from csph.scene.stl import stl_surfaces
from csph.scene.walls import wall_geometries
from csph.sph.kinds import FLUID

AXES = "xyz"


def cavity_volume(case: Case, surfaces: dict | None = None) -> float | None:
    """Volume the fluid can fill [m^3; 2D m^2], or None when the walls do not enclose one: the inside of
    the enclosing walls (csph.scene.region.cavity_walls) less the obstacles (each wall's solid_volume,
    csph.scene.walls); `surfaces`: the STL walls' surfaces by wall index (csph.scene.stl.stl_surfaces),
    read when not given."""
    found = cavity_walls(case)
    if found is None:
        return None
    kind, indices = found
    walls = wall_geometries(case, surfaces)
    if kind == "domain":
        total = math.prod(hi - lo for lo, hi in zip(case.domain.min, case.domain.max))
    else:
        total = sum(walls[i].cavity_volume() for i in indices)
    for g in walls:
        solid = g.solid_volume()
        if solid:
            total -= solid
    return total


def lost_mask(case: Case, position: np.ndarray, kind: np.ndarray, lower, upper, periodic,
              surfaces: dict | None = None, time: float = 0.0) -> np.ndarray:
    """Fluid particles more than d0/2 on the solid side of some wall (csph.scene.region.solid_side;
    `surfaces` as for cavity_volume)."""
    fluid = kind == FLUID
    if surfaces is None:
        surfaces = stl_surfaces(case)  # read once for every wall's test
    lost = np.zeros(len(position), dtype=bool)
    lost[fluid] = behind_walls(case, position[fluid], 0.5 * case.particles.spacing, lower, upper, periodic,
                               surfaces, time)
    return lost


def jet_rope(x: np.ndarray, u: np.ndarray, ids: np.ndarray, s: np.ndarray, g, width: float, section: int,
             speed: float, phases: int = 4, layer: int = 1, trace: list | None = None):
    """(contact, bend): the lateral offsets from the inlet's axis of the centroid of the jet's last
    section still falling free (the contact point, where it meets the floor, the pile or a pool) and
    the largest over its sections from the exit down to there.

    The sections are material: the jet's particles in the order they left the nozzle (ids grow with
    each released layer), `section` at a time (the layers of one inlet width), newest first. So a
    folded or coiled rope is followed along its length: each limb of a fold is a section of its own,
    where a slice across the axis would hold both limbs and put their centroid between them. x, u: the
    jet's fluid positions and velocities; s: their distances downstream of the exit (fluid upstream of
    it is left out). The walk from the nozzle stops at the first section
    - whose mean downstream speed is below a tenth of the inlet speed: the rope has landed;
    - or that lies in a slab across the axis (one width thick) whose fluid within four widths of the
      axis spreads sideways by more than 1.5 widths (RMS from its centroid; a round jet's is 0.35
      widths): the pile's top or a pool, into which a fast jet plunges and goes on moving down.
    What lies beyond (the pile, the pool, fluid there before the inflow) is not the jet.

    Where the sections' boundaries fall along the rope moves the contact point: by 0.18 of a width in
    the median output and up to 0.34 (the D / 8 round jet, t = 0.15 to 0.3 s, four boundaries). So the
    walk is made `phases` times, its boundaries shifted by about 1 / phases of a section each time, in
    whole released layers of `layer` particles (the newest, at the exit, are left out of the shifted
    walks), and the offsets returned are the means over the walks.

    trace: a list that gets, for each section of the first walk, (mean s, lateral offset, mean downstream
    speed, what ends the walk there: "" to go on, "slow" or "wide"), for studies of where the contact lies."""
    keep = s >= 0.0
    if not keep.any():
        return 0.0, 0.0
    x, u, ids, s = x[keep], u[keep], ids[keep], s[keep]
    lateral = x - g.centre - s[:, None] * g.normal
    near = (lateral * lateral).sum(axis=1) <= (4.0 * width) ** 2
    slab = np.floor(s[near] / width).astype(np.int64)
    slabs = int(slab.max()) + 1 if len(slab) else 0
    count = np.maximum(np.bincount(slab, minlength=slabs), 1).astype(float)
    centre = np.stack([np.bincount(slab, weights=lateral[near, a], minlength=slabs)
                       for a in range(x.shape[1])], axis=1) / count[:, None]
    square = np.bincount(slab, weights=(lateral[near] ** 2).sum(axis=1), minlength=slabs) / count
    wide = np.sqrt(np.maximum(square - (centre * centre).sum(axis=1), 0.0)) > 1.5 * width
    order = np.argsort(-ids, kind="stable")
    down = u @ g.normal
    section = max(int(section), 3)
    layer = max(int(layer), 1)
    layers = max(section // layer, 1)
    phases = max(1, min(int(phases), layers))
    contacts, bends = [], []
    for phase in range(phases):
        contact = bend = 0.0
        for first in range(((phase * layers) // phases) * layer, len(order), section):
            part = order[first:first + section]
            if len(part) < 3:
                break
            offset = lateral[part].mean(axis=0)
            slow = down[part].mean() < 0.1 * speed
            k = int(np.floor(s[part].mean() / width))
            spread = k >= slabs or wide[k]
            if trace is not None and phase == 0:
                trace.append((float(s[part].mean()), float(np.sqrt(offset @ offset)), float(down[part].mean()),
                              "slow" if slow else "wide" if spread else ""))
            if slow or spread:
                break
            contact = float(np.sqrt(offset @ offset))
            bend = max(bend, contact)
        contacts.append(contact)
        bends.append(bend)
    return float(np.mean(contacts)), float(np.mean(bends))


def excursion_amplitude(excursions) -> float:
    """The amplitude of a contact point's lateral motion over a window of outputs: the 90th percentile of
    its distances from the axis. A coiling rope lays its contact point round a circle, at the coil's
    radius all the time; a folding one swings it from side to side through the axis, so its median
    distance is only about 0.7 of the fold's half-width (sin 45 degrees of a sinusoidal swing) while its
    90th percentile is 0.99 of the half-width. The percentile, not the largest value, so that one
    splashing output does not set it."""
    values = np.asarray(excursions, dtype=float)
    return float(np.percentile(values, 90)) if len(values) else 0.0


def contact_after_landing(jet_length, excursion, time):
    """(landing time, excursions from then on) of one inlet's jet from its diagnostics.csv columns: it has
    landed at the first output whose front lies within 2 % of its longest reach. None if it never left
    the exit."""
    jet_length, excursion = np.asarray(jet_length, dtype=float), np.asarray(excursion, dtype=float)
    if not len(jet_length) or jet_length.max() <= 0.0:
        return None
    landed = int(np.flatnonzero(jet_length >= 0.98 * jet_length.max())[0])
    return float(time[landed]), excursion[landed:]


def nearest_inlet(points: np.ndarray, geometries) -> np.ndarray | None:
    """The index of the inlet whose axis is nearest to each point (the jet each fluid particle belongs to,
    for every per-inlet measure: jet length, excursion, bend and front), by the distance from the axis
    line through the exit's centre along the inflow direction; None with fewer than two inlets (all the
    fluid is the one jet's)."""
    if len(geometries) < 2:
        return None
    lateral = []
    for g in geometries:
        rel = points - g.centre
        along = rel @ g.normal
        lateral.append(np.sqrt(np.maximum((rel * rel).sum(axis=1) - along * along, 0.0)))
    return np.argmin(np.stack(lateral), axis=0)


class FillMeasures:
    """The fill measures of a run: what is fixed per run (the cavity, the inlets' sections) is found once."""

    def __init__(self, case: Case, scene):
        """`scene`: the run's scene (under MPI a rank's share of it: the measures are taken on the gathered
        state)."""
        self.case = case
        self.lower, self.upper, self.periodic = scene.lower, scene.upper, scene.periodic
        # the STL surfaces are read once per run, not at every diagnostics row
        self.surfaces = scene.surfaces if scene.surfaces is not None else stl_surfaces(case)
        self.cavity = cavity_volume(case, self.surfaces)
        self.geometries = scene.inlet_geometries or []
        self.speeds = [inlet_peak_speed(inlet, case.dimension) for inlet in case.inlets]
        # a jet section for the contact point: the layers released over one inlet width
        d0 = case.particles.spacing
        self.sections = [len(g.offsets) * max(1, round(2.0 * g.half_widths[0] / d0)) for g in self.geometries]

    def columns(self) -> list[tuple[str, str]]:
        cols = [("lost_particles", "1"), ("fill_fraction", "1")]
        for k in range(len(self.geometries)):
            cols += [(f"inlet{k}_jet_length", "m"), (f"inlet{k}_excursion", "m"), (f"inlet{k}_bend", "m"),
                     (f"inlet{k}_front", "m")]
        return cols

    def measure(self, state, outside: int, time: float = 0.0, traces: dict | None = None) -> dict:
        """The row's fill measures; traces: inlet index -> a list for jet_rope's trace of that inlet's jet."""
        n = state.n_owned
        x = state.position[:n]
        kind = state.kind[:n]
        fluid = kind == FLUID
        xf = x[fluid]
        region = (self.lower, self.upper, self.periodic, self.surfaces)
        tol = 0.5 * self.case.particles.spacing
        # each wall's solid side once: an STL mould's is also what bounds the cavity
        sides = solid_sides(self.case, xf, tol, *region, time)
        behind = behind_walls(self.case, xf, tol, *region, time, sides=sides)
        row = {"lost_particles": int(behind.sum()) + int(outside)}
        # only the fluid in the cavity fills it: not the jet above an open top, nor fluid that left
        filling = enclosed(self.case, xf, tol, *region, sides=sides) & ~behind
        volume = float(state.mass[:n][fluid][filling].sum() / self.case.fluid.density)
        row["fill_fraction"] = volume / self.cavity if self.cavity else 0.0
        if not self.geometries:
            return row
        uf = state.velocity[:n][fluid]
        idf = state.id[:n][fluid]
        owner = nearest_inlet(xf, self.geometries)
        for k, (g, inlet) in enumerate(zip(self.geometries, self.case.inlets)):
            length = excursion = bend = front = 0.0
            # this inlet's jet: the fluid whose nearest inlet axis is this one's (all of it with one inlet)
            mine = owner == k if owner is not None else slice(None)
            xm = xf[mine]
            if len(xm):
                s = g.signed_distance(xm)
                near = g.in_footprint(xm, 4.0 * g.half_widths[0]) & (s > 0)
                length = float(s[near].max()) if near.any() else 0.0
                front = float(np.sqrt(((xm - g.centre) ** 2).sum(axis=1)).max())
                excursion, bend = jet_rope(xm, uf[mine], idf[mine], s, g, 2.0 * g.half_widths[0],
                                           self.sections[k], self.speeds[k], layer=len(g.offsets),
                                           trace=traces.get(k) if traces is not None else None)
            row[f"inlet{k}_jet_length"] = length
            row[f"inlet{k}_excursion"] = excursion
            row[f"inlet{k}_bend"] = bend
            row[f"inlet{k}_front"] = front
        return row


def snapshot_fill_measures(run_dir: Path, with_traces: bool = False) -> tuple[list[str], list[dict]]:
    """The fill measures of a run folder's snapshots, as diagnostics.csv's fill columns are taken: (the
    measure names, one row per snapshot in time order with "time" and "n_fluid" besides). Particles that
    left the search region count as lost only where the snapshot still holds them behind a wall: a
    snapshot does not record how many the run found outside. with_traces: each row's "traces" too, per inlet
    the sections jet_rope walked (its trace)."""
    from csph.case.loader import load_case
    from csph.errors import CsphError
    from csph.io.snapshots import read_snapshot
    from csph.scene.build import build_scene

    case_file = run_dir / "case.yaml"
    if not case_file.is_file():
        raise CsphError(f"{run_dir}: not a csph run folder (no case.yaml); give the folder `csph run` wrote")
    case = load_case(case_file).case
    fill = FillMeasures(case, build_scene(case))
    names = [c[0] for c in fill.columns()]
    rows = []
    for path in sorted((run_dir / "snapshots").glob("snapshot_*.h5")):
        snap = read_snapshot(path)
        state = SimpleNamespace(n_owned=len(snap["kind"]), position=snap["position"], kind=snap["kind"],
                                mass=snap["mass"], velocity=snap["velocity"], id=snap["id"])
        time = float(snap["time"])
        row = {"time": time, "n_fluid": int(np.count_nonzero(snap["kind"] == FLUID))}
        traces = {k: [] for k in range(len(case.inlets))} if with_traces else None
        row.update(fill.measure(state, 0, time, traces))
        if with_traces:
            row["traces"] = traces
        rows.append(row)
    return names, rows
