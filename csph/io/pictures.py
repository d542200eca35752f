"""Pictures without a display (matplotlib's Agg backend): `csph plot RUN` and `csph preview CASE`.

- diagnostics time series: one panel per column group (counts, energy and speed, density error,
  volumes, fill measures), against time;
- particle views: a 3D scatter (3D runs) and a slice through the middle of the fluid normal to a
  chosen axis, coloured by a field (a velocity component, speed, pressure, density or a polymer
  stress component), walls in grey and inlet reserves in black, a legend naming them;
- preview: the initial particles of a case as pictures and as a VTK file (.vtu, meshio) that
  ParaView opens, with the kind as a point field, so the mould can be checked before a long run.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from csph.sph.kinds import FLUID, RESERVE, WALL

FIELDS = ("u", "v", "w", "speed", "pressure", "density")
WALL_POINTS = 8000  # wall particles drawn in a 3D view
WALL_COLOUR = "0.3"
FLUID_COLOUR = "tab:blue"  # fluid whose field is the same everywhere


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


STRESS_COMPONENTS = {2: ("xx", "yy", "xy", "zz"), 3: ("xx", "yy", "zz", "xy", "xz", "yz")}  # snapshot storage order


class FieldError(ValueError):
    """A --field that this run does not have; its message names the value, what exists and the fix."""


def field_names(dim: int, modes: int) -> str:
    """The fields a run of `dim` dimensions with `modes` polymer modes can be coloured by, in words."""
    text = ", ".join(f for f in FIELDS if f != "w" or dim == 3)
    if modes:
        which = "mode 0, the only one" if modes == 1 else f"modes 0 to {modes - 1}"
        text += (f" and the polymer stress tau_<{'|'.join(STRESS_COMPONENTS[dim])}>[_<mode>] for {which} "
                 f"(without _<mode>, mode 0)")
    return text


def parse_field(field: str, dim: int, modes: int) -> tuple:
    """The field as ("velocity", axis), ("speed",), ("pressure",), ("density",) or ("tau", component, mode)
    for a run of `dim` dimensions and `modes` polymer modes (0 for a Newtonian run); FieldError, naming the
    fields the run has, when it has no such field."""
    known = f"this run's fields are {field_names(dim, modes)}"
    if field in ("u", "v", "w"):
        axis = "uvw".index(field)
        if axis >= dim:
            raise FieldError(f"{field!r} is the z velocity and this run is {dim}D; {known}; give e.g. --field v")
        return ("velocity", axis)
    if field in ("speed", "pressure", "density"):
        return (field,)
    if not field.startswith("tau_"):
        raise FieldError(f"{field!r} is not a field; {known}; give one of them, e.g. --field speed")
    if not modes:
        raise FieldError(f"{field!r} is a polymer stress and this run's fluid is Newtonian (its snapshots hold no "
                         f"polymer stress); {known}; give one of them, e.g. --field speed")
    parts = field.split("_")
    comps = STRESS_COMPONENTS[dim]
    if len(parts) > 3 or parts[1] not in comps:
        raise FieldError(f"{field!r} is not a polymer stress component of this {dim}D run; {known}; give e.g. "
                         f"--field tau_xy")
    if len(parts) == 2:
        return ("tau", comps.index(parts[1]), 0)
    example = f"--field tau_{parts[1]}_{modes - 1}" if modes > 1 else f"--field tau_{parts[1]}"
    if not parts[2].isdigit():
        raise FieldError(f"{field!r} asks for polymer mode {parts[2]!r}, which is not a mode number; {known}; "
                         f"give e.g. {example}")
    if int(parts[2]) >= modes:
        have = "one mode, mode 0" if modes == 1 else f"{modes} modes, numbered from 0 (0 to {modes - 1})"
        raise FieldError(f"{field!r} asks for polymer mode {int(parts[2])} and this run's fluid has {have}; "
                         f"{known}; give e.g. {example}")
    return ("tau", comps.index(parts[1]), int(parts[2]))


def snapshot_layout(snapshot: dict) -> tuple[int, int]:
    """(dimension, polymer modes) of a snapshot; 0 modes when it holds no polymer stress."""
    dim = snapshot["velocity"].shape[1]
    stress = snapshot.get("polymer_stress")
    return dim, (stress.shape[1] if stress is not None else 0)


def field_values(snapshot: dict, field: str) -> np.ndarray:
    """A per-particle scalar of a snapshot by name (FIELDS, or tau_<component>[_<mode>] for polymer stress);
    FieldError when the snapshot has no such field."""
    vel = snapshot["velocity"]
    spec = parse_field(field, *snapshot_layout(snapshot))
    if spec[0] == "velocity":
        return vel[:, spec[1]]
    if spec[0] == "speed":
        return np.sqrt((vel**2).sum(axis=1))
    if spec[0] == "tau":
        return snapshot["polymer_stress"][:, spec[2], spec[1]]
    return snapshot[spec[0]]


def particle_pictures(snapshot: dict, field: str, stem: Path, title: str, spacing: float,
                      slice_axis: int | None = None, max_points: int = 200_000) -> list[Path]:
    """PNG views of one snapshot: a 3D scatter (3D only) and a slice one spacing either side of the
    fluid's mid-plane; returns the files written."""
    plt = _pyplot()
    x = snapshot["position"]
    kind = snapshot["kind"]
    dim = x.shape[1]
    fluid = kind == FLUID
    values = field_values(snapshot, field) if fluid.any() else np.zeros(len(kind))
    written = []
    rng = np.random.default_rng(0)

    def thin(mask):
        idx = np.flatnonzero(mask)
        return rng.choice(idx, max_points, replace=False) if len(idx) > max_points else idx

    # a field that is the same for every fluid particle (the speed of fluid at rest) gets one colour and
    # no colour bar: a bar spanning a single value says nothing
    constant = not fluid.any() or bool(np.all(values[fluid] == values[fluid][0]))
    fluid_label = (f"fluid, {field} {values[fluid][0]:.4g} everywhere" if fluid.any() and constant else "fluid")

    def draw_fluid(ax, rows, coords, size):
        if constant:
            return ax.scatter(*coords, s=size, c=FLUID_COLOUR, label=fluid_label)
        return ax.scatter(*coords, s=size, c=values[rows], cmap="viridis", label=fluid_label)

    def finish(fig, ax, sc):
        if not constant:
            fig.colorbar(sc, ax=ax, shrink=0.7 if dim == 3 else 1.0, label=field)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper right", fontsize=8, markerscale=3, framealpha=0.8)

    if dim == 3:
        fig = plt.figure(figsize=(7, 6))
        ax = fig.add_subplot(projection="3d")
        f = thin(fluid)
        # walls: a random share of at most WALL_POINTS, dark and translucent, drawn first so that the
        # fluid stays in front; enough points to show the shape of a mould, too few to hide the fluid
        walls = np.flatnonzero(kind == WALL)
        w = rng.choice(walls, WALL_POINTS, replace=False) if len(walls) > WALL_POINTS else walls
        if len(w):
            ax.scatter(*x[w].T, s=3, c=WALL_COLOUR, alpha=0.25, depthshade=False, label="walls")
        sc = draw_fluid(ax, f, x[f].T, size=2) if len(f) else None
        r = thin(kind == RESERVE)
        if len(r):
            ax.scatter(*x[r].T, s=2, c="k", label="inlet reserve")
        finish(fig, ax, sc)
        extent = np.ptp(x, axis=0) if len(x) else np.ones(3)
        ax.set_box_aspect(tuple(np.maximum(extent, 0.05 * extent.max() if extent.max() > 0 else 1.0)))  # true shape
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
        ax.set_title(title)
        path = stem.with_name(stem.name + "_3d.png")
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
    # the slice: particles within d of the mid-plane of the fluid (or of everything when there is none)
    axis = (1 if slice_axis is None else slice_axis) if dim == 3 else None
    shown = [a for a in range(dim) if a != axis][:2]
    ref = x[fluid] if fluid.any() else x
    mid = 0.5 * (ref[:, axis].min() + ref[:, axis].max()) if dim == 3 else 0.0
    near = np.ones(len(x), dtype=bool) if dim == 2 else np.abs(x[:, axis] - mid) <= spacing
    fig, ax = plt.subplots(figsize=(7, 6))
    w = near & (kind == WALL)
    if w.any():
        ax.scatter(x[w, shown[0]], x[w, shown[1]], s=1, c="0.6", label="walls")
    f = near & fluid
    sc = draw_fluid(ax, f, (x[f, shown[0]], x[f, shown[1]]), size=3) if f.any() else None
    r = near & (kind == RESERVE)
    if r.any():
        ax.scatter(x[r, shown[0]], x[r, shown[1]], s=3, c="k", label="inlet reserve")
    finish(fig, ax, sc)
    ax.set_aspect("equal")
    ax.set_xlabel(f"{'xyz'[shown[0]]} [m]")
    ax.set_ylabel(f"{'xyz'[shown[1]]} [m]")
    ax.set_title(title + (f", slice {'xyz'[axis]} = {mid:.4g} m" if dim == 3 else ""))
    path = stem.with_name(stem.name + ("_slice.png" if dim == 3 else ".png"))
    fig.savefig(path, dpi=120)
    plt.close(fig)
    written.append(path)
    return written


GROUPS = [
    ("particles", ["n_fluid", "n_wall", "n_inlet_reserve", "n_fluid_corrected"]),
    ("motion", ["max_speed"]),
    ("energy", ["kinetic_energy"]),
    ("density error", ["max_density_error"]),
    ("volume", ["fluid_volume", "injected_volume", "inflow_volume"]),
    ("fill", ["fill_fraction", "lost_particles"]),
]


def diagnostics_pictures(diagnostics: dict, path: Path) -> Path:
    """All diagnostics against time on one PNG (one panel per group, the jet measures in the last)."""
    plt = _pyplot()
    jets = sorted(k for k in diagnostics if k.startswith("inlet"))
    groups = [(name, [c for c in cols if c in diagnostics]) for name, cols in GROUPS]
    groups = [(n, c) for n, c in groups if c]
    if jets:
        groups.append(("jets [m]", jets))
    fig, axes = plt.subplots(len(groups), 1, figsize=(8, 2.2 * len(groups)), sharex=True)
    axes = np.atleast_1d(axes)
    t = diagnostics["time"]
    for ax, (name, cols) in zip(axes, groups):
        for c in cols:
            ax.plot(t, diagnostics[c], label=c)
        ax.set_ylabel(name)
        ax.legend(fontsize=7, loc="best")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_preview_vtu(path: Path, scene) -> Path:
    """The initial particles as a VTK unstructured grid of vertices, with kind, velocity and mass."""
    import meshio

    x = scene.position
    points = np.zeros((len(x), 3))
    points[:, : x.shape[1]] = x
    velocity = np.zeros((len(x), 3))
    velocity[:, : x.shape[1]] = scene.velocity
    cells = [("vertex", np.arange(len(x)).reshape(-1, 1))]
    mesh = meshio.Mesh(points, cells, point_data={"kind": scene.kind.astype(np.int32), "velocity": velocity,
                                                  "mass": scene.mass, "density": scene.density})
    mesh.write(path)
    return path
