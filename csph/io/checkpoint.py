"""Checkpoints: the complete state of a simulation in one HDF5 file, and a simulation restored from it.

A checkpoint holds every per-particle array of the state (reservoirs, polymer stress, the rates the
next step starts from and the positions the neighbour list was last built at), the step, time and
time step, the integrator's measures, the inlets' state, the resolved case and the csph version, and
a SHA-256 checksum per dataset. It is written to a temporary name, flushed and fsync'ed, then renamed,
so an earlier checkpoint is never damaged by a later write (a process killed mid-write leaves only a
`.tmp` file behind).

A restored simulation continues bit for bit as the uninterrupted run would (same machine, same thread
count): nothing is re-evaluated; the neighbour list is rebuilt from the positions it was built at, in
the particle order it was built in, which reproduces it exactly.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import h5py
import numpy as np

from csph import __version__
from csph.errors import CsphError
from csph.io.atomic import atomic_h5

FORMAT = "csph-checkpoint"
FORMAT_VERSION = 1


class CheckpointError(CsphError):
    """A checkpoint that cannot be read or does not match its checksums."""

    exit_code = 2


def _digest(array: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(array).tobytes()).hexdigest()


def write_checkpoint(path: Path, sim, resolved_case_yaml: str, run_state: dict | None = None) -> Path:
    """Write `sim` to `path` atomically; `run_state` holds the run loop's counters (snapshot index, wall
    seconds so far). Returns the path."""
    path = Path(path)
    s = sim.state
    nl = sim.system.neighbours
    size = sum(a.nbytes for a in vars(s).values() if isinstance(a, np.ndarray))
    with atomic_h5(path, size) as f:
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["csph_version"] = __version__
        f.attrs["time"] = float(sim.time)
        f.attrs["step"] = int(sim.step_count)
        f.attrs["dt"] = float(sim.dt)
        f.attrs["case_yaml"] = resolved_case_yaml
        it = sim.integrator
        f.attrs["integrator"] = json.dumps({"umax": it.umax, "amax": it.amax, "density_error": it.density_error,
                                            "finite": bool(it.finite)})
        f.attrs["n_owned"] = int(s.n_owned)
        for key, value in (run_state or {"snapshot_index": 0, "wall_seconds": 0.0}).items():
            f.attrs[key] = value
        if sim.inflow is not None:
            f.attrs["inflow"] = json.dumps({"states": [st.to_dict() for st in sim.inflow.states],
                                            "next_id": sim.inflow.next_id})
        g = f.create_group("state")
        for name, array in vars(s).items():
            if isinstance(array, np.ndarray):
                ds = g.create_dataset(name, data=array)
                ds.attrs["sha256"] = _digest(array)
        if nl.reference_position is not None:
            ds = f.create_dataset("neighbours/reference_position", data=nl.reference_position)
            ds.attrs["sha256"] = _digest(nl.reference_position)
    try:  # make the rename itself durable
        fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError:
        pass
    return path


def read_checkpoint(path: Path) -> dict:
    """Everything in a checkpoint, checksums verified."""
    path = Path(path)
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        raise CheckpointError(f"{path}: not a readable HDF5 checkpoint ({e})") from None
    with f:
        if f.attrs.get("format") != FORMAT:
            raise CheckpointError(f"{path}: not a csph checkpoint (no format attribute {FORMAT!r})")
        out = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
        arrays = {}
        for name, ds in f["state"].items():
            data = np.asarray(ds)
            if _digest(data) != ds.attrs["sha256"]:
                raise CheckpointError(f"{path}: dataset state/{name} does not match its checksum; the file is "
                                      f"damaged: restart from an earlier checkpoint")
            arrays[name] = data
        out["state"] = arrays
        if "neighbours" in f:
            ds = f["neighbours/reference_position"]
            data = np.asarray(ds)
            if _digest(data) != ds.attrs["sha256"]:
                raise CheckpointError(f"{path}: dataset neighbours/reference_position does not match its checksum")
            out["reference_position"] = data
    return out


def restore_simulation(data: dict, case):
    """A Simulation of `case` in the state of a checkpoint read by read_checkpoint."""
    from csph.engine.simulation import Simulation

    sim = Simulation(case)
    s = sim.state
    for name, array in data["state"].items():
        setattr(s, name, np.array(array))
    s.n_owned = int(data["n_owned"])
    sim.time = float(data["time"])
    sim.step_count = int(data["step"])
    sim.dt = float(data["dt"])
    it = json.loads(data["integrator"])
    sim.integrator.umax, sim.integrator.amax = it["umax"], it["amax"]
    sim.integrator.density_error, sim.integrator.finite = it["density_error"], it["finite"]
    if sim.inflow is not None and "inflow" in data:
        from csph.engine.inflow import InletState

        inflow = json.loads(data["inflow"])
        sim.inflow.states = [InletState(**st) for st in inflow["states"]]
        sim.inflow.next_id = inflow["next_id"]
    nl = sim.system.neighbours
    reference = data.get("reference_position")
    if reference is not None:
        if reference.shape == s.position.shape:
            # the list as it was built: from those positions, in this particle order
            nl.build(reference, s.kind, s.n_owned)
        nl.reference_position = np.array(reference)
    return sim
