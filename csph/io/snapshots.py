"""HDF5 snapshots, one file per output time (layout in docs/output-format.md)."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from csph import __version__
from csph.io.atomic import atomic_h5
from csph.sph.kinds import FLUID, RESERVE, WALL

SNAPSHOT_FIELDS = {
    # name: (unit, description)
    "id": ("1", "global particle id, stable for the whole run"),
    "kind": ("1", f"{FLUID} fluid, {WALL} wall, {RESERVE} inlet reserve"),
    "position": ("m", "particle position"),
    "velocity": ("m/s", "particle velocity"),
    "density": ("kg/m^3", "particle density"),
    "pressure": ("Pa", "particle pressure"),
    "mass": ("kg", "particle mass"),
}


# written when the run carries them
OPTIONAL_FIELDS = {
    "polymer_stress": ("Pa", "polymer stress per mode, (particles, modes, components): 3D (xx, yy, zz, xy, xz, yz), "
                             "2D (xx, yy, xy, zz)"),
}


# the rows an output time reads (under MPI gathered on rank 0, csph.engine.run): the snapshot's fields, and
# for the diagnostics and the fill measures the classification and the inlets
OUTPUT_ROWS = tuple(SNAPSHOT_FIELDS) + tuple(OPTIONAL_FIELDS) + ("corrected", "inlet")


def snapshot_name(index: int) -> str:
    return f"snapshot_{index:06d}.h5"


def write_snapshot(path: Path, state, time: float, step: int, dt: float, case_name: str = "") -> None:
    """Write the owned particles of `state`; written to a temporary name, then renamed."""
    n = state.n_owned
    fields = dict(SNAPSHOT_FIELDS)
    fields.update({k: v for k, v in OPTIONAL_FIELDS.items() if getattr(state, k, None) is not None})
    size = sum(getattr(state, name)[:n].nbytes for name in fields)
    with atomic_h5(Path(path), size) as f:
        f.attrs["time"] = float(time)
        f.attrs["step"] = int(step)
        f.attrs["dt"] = float(dt)
        f.attrs["dimension"] = int(state.dim)
        f.attrs["csph_version"] = __version__
        f.attrs["case"] = case_name
        f.attrs["time_unit"] = "s"
        f.attrs["dt_unit"] = "s"
        g = f.create_group("particles")
        for name, (unit, description) in fields.items():
            data = getattr(state, name)[:n]
            ds = g.create_dataset(name, data=data)
            ds.attrs["unit"] = unit
            ds.attrs["description"] = description


def read_snapshot(path: Path) -> dict:
    """All datasets of /particles as arrays, plus the attributes time, step, dt."""
    with h5py.File(path, "r") as f:
        out = {name: np.asarray(ds) for name, ds in f["particles"].items()}
        out.update({k: f.attrs[k] for k in ("time", "step", "dt")})
    return out
