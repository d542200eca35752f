"""diagnostics.csv: one row per diagnostics time (columns in docs/output-format.md)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from csph.case.derived import counts_by_kind
from csph.sph.kinds import FLUID

COLUMNS = [
    ("step", "1"), ("time", "s"), ("dt", "s"), ("n_fluid", "1"), ("n_wall", "1"), ("n_inlet_reserve", "1"),
    ("n_fluid_corrected", "1"), ("kinetic_energy", "J"), ("max_speed", "m/s"), ("max_density_error", "1"), ("momentum_x", "kg m/s"),
    ("momentum_y", "kg m/s"), ("momentum_z", "kg m/s"), ("fluid_volume", "m^3"), ("injected_volume", "m^3"),
    ("inflow_volume", "m^3"), ("lost_particles", "1"), ("fill_fraction", "1"), ("wall_seconds", "s"),
]


def measure(state, rest_density: float) -> dict:
    n = state.n_owned
    kind = state.kind[:n]
    fluid = kind == FLUID
    v = state.velocity[:n][fluid]
    m = state.mass[:n][fluid]
    speed2 = np.einsum("ij,ij->i", v, v)
    mom = (m[:, None] * v).sum(axis=0) if len(m) else np.zeros(state.dim)
    rho = state.density[:n][fluid]
    counts = counts_by_kind(kind)
    return {
        "n_fluid": counts["fluid"],
        "n_wall": counts["wall"],
        "n_inlet_reserve": counts["inlet_reserve"],
        # fluid particles on the corrected (KGC) gradient branch; the rest use plain SPH
        "n_fluid_corrected": int(np.count_nonzero(state.corrected[:n] & fluid)) if len(state.corrected) else 0,
        "kinetic_energy": float(0.5 * (m * speed2).sum()),
        "max_speed": float(np.sqrt(speed2.max())) if len(speed2) else 0.0,
        "max_density_error": float(np.abs(rho / rest_density - 1).max()) if len(rho) else 0.0,
        "momentum_x": float(mom[0]),
        "momentum_y": float(mom[1]),
        "momentum_z": float(mom[2]) if state.dim == 3 else 0.0,
        # the fluid's volume at the rest density, sum of m / rho0: what mass conservation keeps
        "fluid_volume": float(m.sum() / rest_density),
    }


def inflow_measures(inflow) -> dict:
    """Volume the inlets have released as fluid (sum of m / rho0) and the integral of U A dt."""
    if inflow is None:
        return {"injected_volume": 0.0, "inflow_volume": 0.0}
    return {"injected_volume": float(sum(inflow.injected_volumes())),
            "inflow_volume": float(sum(inflow.expected_volumes()))}


class DiagnosticsWriter:
    def __init__(self, path: Path, extra_columns=(), append: bool = False):
        """`extra_columns`: (name, unit) pairs after the standard ones (the per-inlet fill measures);
        `append`: go on writing rows under an existing header (a restarted run)."""
        self.path = Path(path)
        self.columns = list(COLUMNS) + list(extra_columns)
        self._file = open(self.path, "a" if append else "w", newline="")
        self._writer = csv.writer(self._file)
        if not append:
            self._writer.writerow([f"{name} [{unit}]" if unit != "1" else name for name, unit in self.columns])
        self._file.flush()

    def write(self, row: dict) -> None:
        self._writer.writerow([repr(float(row[name])) if isinstance(row[name], float) else row[name]
                               for name, _ in self.columns])
        self._file.flush()

    def close(self):
        self._file.close()


def read_diagnostics(path: Path) -> dict[str, np.ndarray]:
    """Columns of diagnostics.csv by bare name (units stripped)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    names = [h.split(" [")[0] for h in rows[0]]
    data = np.array([[float(x) for x in r] for r in rows[1:]]) if len(rows) > 1 else np.zeros((0, len(names)))
    return {name: data[:, k] for k, name in enumerate(names)}
