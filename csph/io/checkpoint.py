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
    if sim.system.comm.parallel:
        return _write_parallel(path, sim, resolved_case_yaml, run_state)
    s = sim.state
    nl = sim.system.neighbours
    size = sum(a.nbytes for a in vars(s).values() if isinstance(a, np.ndarray))
    with atomic_h5(path, size) as f:
        _write_attributes(f, sim, resolved_case_yaml, run_state, int(s.n_owned), WRITER_SERIAL)
        g = f.create_group("state")
        for name, array in vars(s).items():
            if isinstance(array, np.ndarray):
                ds = g.create_dataset(name, data=array)
                ds.attrs["sha256"] = _digest(array)
        if nl.reference_position is not None:
            ds = f.create_dataset("neighbours/reference_position", data=nl.reference_position)
            ds.attrs["sha256"] = _digest(nl.reference_position)
    _sync_folder(path)
    return path


# how a checkpoint's rows reached the file, recorded in it (`csph info` shows it)
WRITER_SERIAL, WRITER_RANK0, WRITER_MPIO = "serial", "rank 0, one rank's share at a time", "mpio (every rank its rows)"


def _write_attributes(f, sim, resolved_case_yaml: str, run_state: dict | None, n_owned: int, writer: str) -> None:
    f.attrs["format"] = FORMAT
    f.attrs["writer"] = writer
    f.attrs["format_version"] = FORMAT_VERSION
    f.attrs["csph_version"] = __version__
    f.attrs["time"] = float(sim.time)
    f.attrs["step"] = int(sim.step_count)
    f.attrs["dt"] = float(sim.dt)
    f.attrs["case_yaml"] = resolved_case_yaml
    f.attrs["ranks"] = int(sim.system.comm.size)
    it = sim.integrator
    measures = {"umax": it.umax, "amax": it.amax, "density_error": it.density_error, "finite": bool(it.finite)}
    if hasattr(it, "rate_age"):
        # the extrapolated midpoint's history: how old the rates in the state are
        measures.update(rate_age=it.rate_age, history_age=it.history_age, previous_amax=it.previous_amax)
    f.attrs["integrator"] = json.dumps(measures)
    f.attrs["n_owned"] = n_owned
    for key, value in (run_state or {"snapshot_index": 0, "wall_seconds": 0.0}).items():
        f.attrs[key] = value
    if sim.inflow is not None:
        f.attrs["inflow"] = json.dumps({"states": [st.to_dict() for st in sim.inflow.states],
                                        "next_id": sim.inflow.next_id})


def _sync_folder(path: Path) -> None:
    """Make the rename itself durable."""
    try:
        fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError:
        pass


def mpio_available(comm) -> bool:
    """Whether the ranks can write one checkpoint together with HDF5's MPI-IO driver: an h5py built with
    parallel HDF5 (the pip wheels are not), unless CSPH_NO_MPIO is set (a file system without MPI-IO)."""
    return bool(comm.parallel and getattr(h5py.get_config(), "mpi", False) and not os.environ.get("CSPH_NO_MPIO"))


def _write_mpio(path: Path, sim, resolved_case_yaml: str, run_state: dict | None) -> Path:
    """Every rank writes its owned rows at its offset into one file opened with the `mpio` driver (the
    datasets and attributes are created collectively, with the same values on every rank); rank 0 then
    adds the checksums, reading the datasets back block by block, and renames the file into place."""
    comm = sim.system.comm
    s = sim.state
    n = s.n_owned
    names = s.row_names()
    counts = comm.comm.allgather(n)
    offset, total = int(sum(counts[: comm.rank])), int(sum(counts))
    run_state = comm.bcast(run_state)  # the wall clock differs between ranks; the attributes must not
    tmp = path.with_name(path.name + ".tmp")
    failure = None
    try:
        with h5py.File(tmp, "w", driver="mpio", comm=comm.comm) as f:
            _write_attributes(f, sim, resolved_case_yaml, run_state, total, WRITER_MPIO)
            group = f.create_group("state")
            datasets = [group.create_dataset(name, shape=(total,) + getattr(s, name).shape[1:],
                                             dtype=getattr(s, name).dtype) for name in names]
            if n:
                for name, ds in zip(names, datasets):
                    ds[offset: offset + n] = getattr(s, name)[:n]
    except OSError as e:
        failure = (e.errno, e.strerror, e.filename)
    failure = next((f for f in comm.comm.allgather(failure) if f is not None), None)
    if failure is None and comm.rank == 0:
        try:
            with h5py.File(tmp, "r+") as f:
                for name in names:
                    ds = f["state"][name]
                    ds.attrs["sha256"] = _streamed_digest(ds)
                f.flush()
                os.fsync(f.id.get_vfd_handle())
            os.replace(tmp, path)
            _sync_folder(path)
        except OSError as e:
            failure = (e.errno, e.strerror, e.filename)
    failure = comm.bcast(failure)
    if failure is not None:
        raise OSError(*failure)
    return path


def _write_parallel(path: Path, sim, resolved_case_yaml: str, run_state: dict | None) -> Path:
    """With an MPI-enabled h5py, _write_mpio. Otherwise rank 0 writes the owned rows of every rank in turn into one file (one rank's share in memory at a
    time), the same layout as a serial checkpoint less the neighbour list; a failure there reaches every
    rank as the same OSError."""
    import hashlib

    comm = sim.system.comm
    if mpio_available(comm):
        return _write_mpio(path, sim, resolved_case_yaml, run_state)
    s = sim.state
    names = s.row_names()
    counts = comm.comm.gather(s.n_owned, root=0)
    failure = None
    parts = comm.rows_in_turn(s, names)
    if comm.rank == 0:
        total = int(sum(counts))
        size = sum(getattr(s, name)[: s.n_owned].nbytes for name in names) * comm.size
        try:
            with atomic_h5(path, size) as f:
                _write_attributes(f, sim, resolved_case_yaml, run_state, total, WRITER_RANK0)
                g = f.create_group("state")
                digests = {name: hashlib.sha256() for name in names}
                datasets = {name: g.create_dataset(name, shape=(total,) + getattr(s, name).shape[1:],
                                                   dtype=getattr(s, name).dtype) for name in names}
                offset = 0
                for part in parts:
                    m = len(part["id"])
                    for name in names:
                        block = np.ascontiguousarray(part[name])
                        datasets[name][offset: offset + m] = block
                        digests[name].update(block.tobytes())
                    offset += m
                for name in names:
                    datasets[name].attrs["sha256"] = digests[name].hexdigest()
        except OSError as e:
            failure = (e.errno, e.strerror, e.filename)
            for _ in parts:  # take the other ranks' shares, so that none waits to send
                pass
        else:
            _sync_folder(path)
    else:
        for _ in parts:
            pass
    failure = comm.bcast(failure)
    if failure is not None:
        raise OSError(*failure)
    return path


# rows read at a time when a checkpoint is verified or shared out without loading it whole
BLOCK_ROWS = 1_000_000


def _open(path: Path):
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        raise CheckpointError(f"{path}: not a readable HDF5 checkpoint ({e})") from None
    if f.attrs.get("format") != FORMAT:
        f.close()
        raise CheckpointError(f"{path}: not a csph checkpoint (no format attribute {FORMAT!r})")
    return f


def _streamed_digest(ds) -> str:
    digest = hashlib.sha256()
    for start in range(0, ds.shape[0], BLOCK_ROWS):
        digest.update(np.ascontiguousarray(ds[start: start + BLOCK_ROWS]).tobytes())
    return digest.hexdigest()


def read_checkpoint(path: Path, load: bool = True, verify: bool = True) -> dict:
    """A checkpoint's attributes and (`load`) its arrays, checksums verified (`verify`). With load False
    the checksums are computed block by block, so verifying a checkpoint of any size holds one block of
    rows in memory; the attributes come back with "path" and an empty "state"."""
    path = Path(path)
    with _open(path) as f:
        out = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
        out["path"] = str(path)
        arrays = {}
        datasets = [(f"state/{name}", ds) for name, ds in f["state"].items()]
        if "neighbours" in f:
            datasets.append(("neighbours/reference_position", f["neighbours/reference_position"]))
        for label, ds in datasets:
            if not (load or verify):
                continue
            data = np.asarray(ds) if load else None
            if verify:
                digest = _digest(data) if load else _streamed_digest(ds)
                if digest != ds.attrs["sha256"]:
                    raise CheckpointError(f"{path}: dataset {label} does not match its checksum; the file is "
                                          f"damaged: restart from an earlier checkpoint")
            if load:
                if label.startswith("state/"):
                    arrays[label[len("state/"):]] = data
                else:
                    out["reference_position"] = data
        out["state"] = arrays
    return out


def read_share(path: Path, keep) -> dict:
    """The rows of every per-particle dataset for which keep(position, kind) is True, read block by block:
    one rank's share of a checkpoint. `keep` is called on blocks of rows, so no rank holds more than a
    block of the other ranks' particles."""
    with _open(Path(path)) as f:
        n = int(f.attrs["n_owned"])
        group = f["state"]
        mask = np.zeros(n, dtype=bool)
        for start in range(0, n, BLOCK_ROWS):
            stop = min(start + BLOCK_ROWS, n)
            mask[start:stop] = keep(group["position"][start:stop], group["kind"][start:stop])
        out = {}
        for name, ds in group.items():
            if ds.ndim == 0 or ds.shape[0] != n:  # arrays this run does not carry have no rows
                continue
            parts = [ds[start: min(start + BLOCK_ROWS, n)][mask[start: start + BLOCK_ROWS]]
                     for start in range(0, n, BLOCK_ROWS)]
            out[name] = np.concatenate(parts) if parts else np.zeros((0,) + ds.shape[1:], dtype=ds.dtype)
    return out


def checkpoint_decomposition(path: Path, comm, lower, upper, periodic) -> None:
    """Rank 0 cuts the boxes from a checkpoint's particles (their positions and kinds) and every rank
    gets them: only rank 0 reads every particle's position."""
    cut = None
    if comm.rank == 0:
        with _open(Path(path)) as f:
            n = int(f.attrs["n_owned"])
            comm.decompose(f["state"]["position"][:n], f["state"]["kind"][:n], lower, upper, periodic)
        cut = (comm.decomposition, comm.region)
    comm.decomposition, comm.region = comm.bcast(cut)


def restore_simulation(data: dict, case, comm=None):
    """A Simulation of `case` in the state of a checkpoint read by read_checkpoint. With an MPI
    communicator, each rank keeps the particles in its box of a decomposition of the checkpoint's
    particles, whatever the number of ranks that wrote it."""
    from csph.engine.simulation import Simulation

    sim = Simulation(case, comm=comm)
    s = sim.state
    total = int(data["n_owned"])
    if comm is not None and comm.parallel:
        sc = sim.scene
        # the boxes are cut on rank 0 from the checkpoint's particles; each rank reads its own rows only
        checkpoint_decomposition(data["path"], comm, sc.lower, sc.upper, sc.periodic)
        share = read_share(data["path"], lambda position, kind: comm.mine(position))
        for name in s.row_names():
            if name in share:
                setattr(s, name, np.ascontiguousarray(share[name]))
        _zero_missing_rows(s, share, len(share["id"]))
        s.n_owned = len(share["id"])
        # the halo rows and the neighbour list are built afresh from the new boxes
        sim.system.neighbours.reference_position = None
        _restore_scalars(sim, data)
        if sim.inflow is not None and sim.inflow.next_id is None:
            # the serial run had added no layer yet: the next id is the same on every rank
            largest = int(share["id"].max()) if len(share["id"]) else -1
            sim.inflow.next_id = int(comm.comm.allreduce(largest, op=comm.MPI.MAX)) + 1
        if _fresh_rates_needed(sim, data):
            sim.system.evaluate()
            sim.integrator._measure()
        return sim
    for name, array in data["state"].items():
        setattr(s, name, np.array(array))
    _zero_missing_rows(s, data["state"], len(data["state"]["id"]))
    s.n_owned = total
    _restore_scalars(sim, data)
    nl = sim.system.neighbours
    reference = data.get("reference_position")
    if reference is not None:
        if reference.shape == s.position.shape:
            # the list as it was built: from those positions, in this particle order
            nl.build(reference, s.kind, s.n_owned)
        nl.reference_position = np.array(reference)
    else:
        nl.reference_position = None  # a checkpoint written under MPI: build the list afresh
    if _fresh_rates_needed(sim, data):
        sim.system.evaluate()
        sim.integrator._measure()
    return sim


def _zero_missing_rows(state, present, rows: int) -> None:
    """Arrays this run carries that the checkpoint's writer did not (the rate history, restarting the
    extrapolated midpoint from a predictor-corrector's checkpoint): `rows` rows of zeros, as at a run's
    start, in place of the scene-sized ones the restored state was built with."""
    for name in state.row_names():
        if name not in present:
            array = getattr(state, name)
            setattr(state, name, np.zeros((rows,) + array.shape[1:], dtype=array.dtype))


def _fresh_rates_needed(sim, data: dict) -> bool:
    """A predictor-corrector restarting from the extrapolated midpoint's checkpoint: the rates there are a
    midpoint's, not the present state's, so they are evaluated afresh."""
    return not hasattr(sim.integrator, "rate_age") and "rate_age" in json.loads(data["integrator"])


def _restore_scalars(sim, data: dict) -> None:
    sim.time = float(data["time"])
    sim.step_count = int(data["step"])
    sim.dt = float(data["dt"])
    it = json.loads(data["integrator"])
    sim.integrator.umax, sim.integrator.amax = it["umax"], it["amax"]
    sim.integrator.density_error, sim.integrator.finite = it["density_error"], it["finite"]
    if hasattr(sim.integrator, "rate_age"):
        if "rate_age" in it:
            sim.integrator.rate_age, sim.integrator.history_age = it["rate_age"], it["history_age"]
            sim.integrator.previous_amax = it["previous_amax"]
        else:
            # written by the predictor-corrector: its rates are the present state's, exact for a first step
            sim.integrator.rate_age, sim.integrator.history_age = 0.0, None
            sim.integrator.previous_amax = sim.integrator.amax
    if sim.inflow is not None and "inflow" in data:
        from csph.engine.inflow import InletState

        inflow = json.loads(data["inflow"])
        sim.inflow.states = [InletState(**st) for st in inflow["states"]]
        sim.inflow.next_id = inflow["next_id"]
