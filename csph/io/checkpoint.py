"""Checkpoints: the complete state of a simulation in one HDF5 file.

A checkpoint holds every per-particle array of the state (reservoirs, polymer stress, the rates the
next step starts from and the positions the neighbour list was last built at), the step, time and
time step, the integrator's measures, the inlets' state, the resolved case and the csph version. The
simulation gives them as dicts of arrays and scalars (its state_dict(), its particles' state_dict() or,
under MPI, each rank's owned_rows()); simulation_state() gives the dict back from the attributes, and
csph.engine.restore has the simulation take it (load_state()). It is
written to a temporary name, flushed and fsync'ed, then renamed, so an earlier checkpoint is never
damaged by a later write (a process killed mid-write leaves only a `.tmp` file behind).

Every byte of it is checksummed. A plain-text header in the HDF5 user block (the bytes before the
HDF5 superblock, which HDF5 leaves to the application) holds the SHA-256 of each dataset's bytes, with
where they lie, and the SHA-256 of all the other bytes: the HDF5 metadata, which holds every attribute
(time, step, dt, the integrator's and inlets' state, the resolved case, the versions) and the file's
structure. The file is checked against that header before HDF5 reads any of it, because HDF5 itself
can crash or hang on damaged metadata.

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
# 2: the checksum header covers every byte (format 1 checksummed the datasets only, and is refused)
FORMAT_VERSION = 2
HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
# the largest user block searched for a checksum header, and the bytes hashed per read
HEADER_LIMIT = 1 << 20
HASH_BLOCK_BYTES = 16 << 20

METADATA_CHANGED = ("its HDF5 metadata does not match its checksum: an attribute (the time, step or time step, "
                    "the integrator's or the inlets' state, the resolved case, the format or csph version, the "
                    "rank count, the run loop's counters) or the file's structure changed")


class CheckpointError(CsphError):
    """A checkpoint that cannot be read or does not match its checksums (`damaged`), or one of another
    format version (not `damaged`: the csph that wrote it reads it). The message is
    "PATH does not verify: PROBLEM" or "PATH has PROBLEM"."""

    exit_code = 2

    def __init__(self, path: Path, problem: str, damaged: bool = True):
        self.path, self.problem, self.damaged = Path(path), problem, damaged
        super().__init__(f"{path} does not verify: {problem}" if damaged else f"{path} has {problem}")


def _digest(array: np.ndarray) -> str:
    """The SHA-256 of an array's bytes: those of its contiguous dataset in the file."""
    return hashlib.sha256(np.ascontiguousarray(array).tobytes()).hexdigest()


def _userblock_size(labels) -> int:
    """A user block (a power of two, at least 512 bytes, as HDF5 wants) that holds the checksum header of
    datasets named `labels`: four lines of at most 120 bytes and the csph version, and one line each."""
    needed = 4 * 120 + len(__version__) + sum(118 + len(label) for label in labels)
    size = 512
    while size < needed:
        size *= 2
    return size


def _hash_bytes(raw, start: int, stop: int, digest):
    """`digest` updated with bytes [start, stop) of the open file `raw` (fewer at its end)."""
    raw.seek(start)
    while start < stop:
        block = raw.read(min(HASH_BLOCK_BYTES, stop - start))
        if not block:
            break
        digest.update(block)
        start += len(block)
    return digest


def _seal(path: Path, digests: dict[str, str] | None = None) -> None:
    """Write the checksum header into the user block of the closed checkpoint at `path`: each dataset's
    byte range with the SHA-256 of its bytes (from `digests`, computed as the rows were written, or read
    back here), the SHA-256 of every other byte after the user block, and the header's own SHA-256."""
    ranges = []
    with h5py.File(path, "r") as f:
        userblock = f.userblock_size
        f.visititems(lambda name, item: ranges.append((item.id.get_offset(), item.id.get_storage_size(), name))
                     if isinstance(item, h5py.Dataset) and item.id.get_storage_size() else None)
    with open(path, "r+b") as raw:
        size = os.fstat(raw.fileno()).st_size
        metadata = hashlib.sha256()
        position, entries = userblock, []
        for offset, length, label in sorted(ranges):
            _hash_bytes(raw, position, offset, metadata)
            digest = ((digests or {}).get(label)
                      or _hash_bytes(raw, offset, offset + length, hashlib.sha256()).hexdigest())
            entries.append(f"dataset {offset} {length} {digest} {label}")
            position = offset + length
        _hash_bytes(raw, position, size, metadata)
        lines = [f"{FORMAT} format {FORMAT_VERSION}, csph {__version__}", f"userblock {userblock}", f"size {size}",
                 f"metadata {metadata.hexdigest()}", *entries]
        body = "".join(line + "\n" for line in lines).encode()
        header = body + f"header {hashlib.sha256(body).hexdigest()}\n".encode()
        if len(header) > userblock:
            raise ValueError(f"checksum header of {len(header)} bytes for a user block of {userblock}")
        raw.seek(0)
        raw.write(header.ljust(userblock, b"\0"))
        raw.flush()
        os.fsync(raw.fileno())


def write_checkpoint(path: Path, sim, resolved_case_yaml: str, run_state: dict | None = None) -> Path:
    """Write `sim` to `path` atomically; `run_state` holds the run loop's counters (snapshot index, wall
    seconds so far). Returns the path."""
    path = Path(path)
    comm = sim.system.comm
    state = sim.state_dict()
    if not comm.whole_state:
        # each rank holds a share: the shares go into one file, without the ranks' neighbour lists
        return _write_parallel(path, comm, state, sim.state.owned_rows(), resolved_case_yaml, run_state)
    particles = sim.state.state_dict()
    arrays = {f"state/{name}": array for name, array in particles.items()}
    if state["neighbour_reference"] is not None:
        arrays["neighbours/reference_position"] = state["neighbour_reference"]
    size = sum(a.nbytes for a in arrays.values())
    digests = {}
    with atomic_h5(path, size, userblock_size=_userblock_size(arrays),
                   seal=lambda tmp: _seal(tmp, digests)) as f:
        _write_attributes(f, state, comm.size, resolved_case_yaml, run_state, len(particles["id"]), WRITER_SERIAL)
        for label, array in arrays.items():
            f.create_dataset(label, data=array)
            digests[label] = _digest(array)
    _sync_folder(path)
    return path


# how a checkpoint's rows reached the file, recorded in it (`csph info` shows it)
WRITER_SERIAL, WRITER_RANK0, WRITER_MPIO = "serial", "rank 0, one rank's share at a time", "mpio (every rank its rows)"


def _write_attributes(f, state: dict, ranks: int, resolved_case_yaml: str, run_state: dict | None, n_owned: int,
                      writer: str) -> None:
    """The attributes of a checkpoint: the simulation's state_dict (less the particles), the run loop's
    counters and what wrote it."""
    f.attrs["format"] = FORMAT
    f.attrs["writer"] = writer
    f.attrs["format_version"] = FORMAT_VERSION
    f.attrs["csph_version"] = __version__
    f.attrs["time"] = float(state["time"])
    f.attrs["step"] = int(state["step"])
    f.attrs["dt"] = float(state["dt"])
    f.attrs["case_yaml"] = resolved_case_yaml
    f.attrs["ranks"] = int(ranks)
    f.attrs["integrator"] = json.dumps(state["integrator"])
    f.attrs["n_owned"] = n_owned
    for key, value in (run_state or {"snapshot_index": 0, "wall_seconds": 0.0}).items():
        f.attrs[key] = value
    if state.get("inflow") is not None:
        f.attrs["inflow"] = json.dumps(state["inflow"])


def simulation_state(data: dict) -> dict:
    """The simulation's state_dict (less the particles and the neighbour list) from the attributes that
    read_checkpoint gives."""
    out = {"time": float(data["time"]), "step": int(data["step"]), "dt": float(data["dt"]),
           "integrator": json.loads(data["integrator"])}
    if "inflow" in data:
        out["inflow"] = json.loads(data["inflow"])
    return out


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
    """Whether the ranks can write one checkpoint together with HDF5's MPI-IO driver: ranks that each hold a
    share, and an h5py built with parallel HDF5 (the pip wheels are not), unless CSPH_NO_MPIO is set (a file
    system without MPI-IO)."""
    return bool(not comm.whole_state and getattr(h5py.get_config(), "mpi", False)
                and not os.environ.get("CSPH_NO_MPIO"))


def _write_mpio(path: Path, comm, state: dict, rows: dict, resolved_case_yaml: str, run_state: dict | None) -> Path:
    """Every rank writes its owned rows at its offset into one file opened with the `mpio` driver (the
    datasets and attributes are created collectively, with the same values on every rank); rank 0 then
    writes the checksum header, reading the file back block by block, and renames the file into place."""
    n = len(rows["id"])
    names = list(rows)
    counts = comm.allgather(n)
    offset, total = int(sum(counts[: comm.rank])), int(sum(counts))
    run_state = comm.bcast(run_state)  # the wall clock differs between ranks; the attributes must not
    tmp = path.with_name(path.name + ".tmp")
    failure = None
    try:
        with comm.open_collective_h5(tmp, userblock_size=_userblock_size(f"state/{name}" for name in names)) as f:
            _write_attributes(f, state, comm.size, resolved_case_yaml, run_state, total, WRITER_MPIO)
            group = f.create_group("state")
            datasets = [group.create_dataset(name, shape=(total,) + rows[name].shape[1:], dtype=rows[name].dtype)
                        for name in names]
            if n:
                for name, ds in zip(names, datasets):
                    ds[offset: offset + n] = rows[name]
    except OSError as e:
        failure = (e.errno, e.strerror, e.filename)
    failure = next((f for f in comm.allgather(failure) if f is not None), None)
    if failure is None and comm.rank == 0:
        try:
            _seal(tmp)
            os.replace(tmp, path)
            _sync_folder(path)
        except OSError as e:
            failure = (e.errno, e.strerror, e.filename)
    failure = comm.bcast(failure)
    if failure is not None:
        raise OSError(*failure)
    return path


def _write_parallel(path: Path, comm, state: dict, rows: dict, resolved_case_yaml: str,
                    run_state: dict | None) -> Path:
    """With an MPI-enabled h5py, _write_mpio. Otherwise rank 0 writes the owned rows of every rank in turn
    into one file (one rank's share in memory at a time, its checksums computed as the blocks go by), the
    same layout as a serial checkpoint less the neighbour list; a failure there reaches every rank as the
    same OSError."""
    if mpio_available(comm):
        return _write_mpio(path, comm, state, rows, resolved_case_yaml, run_state)
    names = list(rows)
    counts = comm.gather(len(rows["id"]), root=0)
    failure = None
    parts = comm.rows_in_turn(rows)
    if comm.rank == 0:
        total = int(sum(counts))
        size = sum(rows[name].nbytes for name in names) * comm.size
        try:
            digests = {f"state/{name}": hashlib.sha256() for name in names}
            with atomic_h5(path, size, userblock_size=_userblock_size(digests),
                           seal=lambda tmp: _seal(tmp, {k: d.hexdigest() for k, d in digests.items()})) as f:
                _write_attributes(f, state, comm.size, resolved_case_yaml, run_state, total, WRITER_RANK0)
                g = f.create_group("state")
                datasets = {name: g.create_dataset(name, shape=(total,) + rows[name].shape[1:],
                                                   dtype=rows[name].dtype) for name in names}
                offset = 0
                for part in parts:
                    m = len(part["id"])
                    for name in names:
                        # the bytes as they lie in the file, hashed as they go by
                        block = np.ascontiguousarray(part[name], dtype=datasets[name].dtype)
                        datasets[name][offset: offset + m] = block
                        digests[f"state/{name}"].update(block.tobytes())
                    offset += m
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


# rows read at a time when a checkpoint is shared out without loading it whole
BLOCK_ROWS = 1_000_000


def _open(path: Path):
    """An open checkpoint to read rows from, once read_checkpoint has verified it."""
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        raise CheckpointError(path, f"it is not a readable HDF5 checkpoint ({e})") from None
    if f.attrs.get("format") != FORMAT:
        f.close()
        raise CheckpointError(path, f"it is not a csph checkpoint (no format attribute {FORMAT!r})")
    return f


def verify_checkpoint(path: Path) -> None:
    """Check every byte of a checkpoint against its checksum header, before HDF5 reads any of it;
    CheckpointError naming what does not match (the HDF5 metadata, which holds the attributes, or which
    datasets), or the format version when it is another. Reads the file once, a block at a time."""
    path = Path(path)
    try:
        with open(path, "rb") as raw:
            size = os.fstat(raw.fileno()).st_size
            head = raw.read(HEADER_LIMIT)
            userblock, expected, metadata, ranges, padding = _read_header(path, head)
            if size < expected:
                raise CheckpointError(path, f"it is cut short: {size} of its {expected} bytes are there")
            problems = [] if padding else [
                "the bytes after its checksum header (the rest of the HDF5 user block) changed"]
            if size > expected:
                problems.append(f"it is {size - expected} bytes longer than csph wrote it")
            digest, position, changed = hashlib.sha256(), userblock, []
            for offset, length, expected_digest, label in ranges:
                _hash_bytes(raw, position, offset, digest)
                if _hash_bytes(raw, offset, offset + length, hashlib.sha256()).hexdigest() != expected_digest:
                    changed.append(label)
                position = offset + length
            _hash_bytes(raw, position, expected, digest)
    except OSError as e:
        raise CheckpointError(path, f"it cannot be read ({e.strerror or e})") from None
    if digest.hexdigest() != metadata:
        problems.insert(0, METADATA_CHANGED)
    if changed:
        problems.append(f"dataset {changed[0]} does not match its checksum" if len(changed) == 1 else
                        f"datasets {', '.join(changed)} do not match their checksums")
    if problems:
        raise CheckpointError(path, "; ".join(problems))


def _read_header(path: Path, head: bytes):
    """(user block size, file size, metadata digest, [(offset, length, digest, label)] by offset, whether
    the rest of the user block is the zeros written) from the checksum header at the start of `head`, its
    own checksum checked."""
    if not head.startswith(f"{FORMAT} format ".encode()):
        _refuse_headless(path, head)
    end = head.find(b"\nheader ")
    stop = head.find(b"\n", end + 1) if end >= 0 else -1
    body = head[: end + 1]
    if stop < 0 or head[end + 1: stop] != f"header {hashlib.sha256(body).hexdigest()}".encode():
        raise CheckpointError(path, "its checksum header (the first bytes of the file) does not match its own checksum")
    try:
        lines = body.decode("ascii").splitlines()
        version, _, written_by = lines[0][len(f"{FORMAT} format "):].partition(", csph ")
        if version != str(FORMAT_VERSION):
            _refuse_version(path, version, written_by)
        fields = dict(line.split(" ", 1) for line in lines[1:4])
        userblock, expected, metadata = int(fields["userblock"]), int(fields["size"]), fields["metadata"]
        ranges = []
        for line in lines[4:]:
            kind, offset, length, digest, label = line.split(" ")
            if kind != "dataset":
                raise ValueError(kind)
            ranges.append((int(offset), int(length), digest, label))
    except (ValueError, KeyError):  # a header that checks out but is not this format's: not csph's own
        raise CheckpointError(path, "its checksum header cannot be parsed") from None
    bounds = [userblock] + [x for offset, length, _, _ in ranges for x in (offset, offset + length)] + [expected]
    if bounds != sorted(bounds) or userblock > HEADER_LIMIT:
        raise CheckpointError(path, "its checksum header does not describe the file (byte ranges out of order)")
    return userblock, expected, metadata, ranges, not head[stop + 1: userblock].strip(b"\0")


def _refuse_version(path: Path, version, written_by) -> None:
    raise CheckpointError(
        path, f"checkpoint format {version}, written by csph {written_by}; this csph ({__version__}) reads format "
              f"{FORMAT_VERSION} only, whose checksums cover every byte. Continue it with the csph version that "
              f"wrote it, or start the run again with csph run", damaged=False)


def _refuse_headless(path: Path, head: bytes) -> None:
    """A file with no checksum header: a checkpoint of format 1 (its attributes name the format and csph
    version), one whose first bytes are damaged, or not a checkpoint."""
    if not head.startswith(HDF5_SIGNATURE):
        raise CheckpointError(path, "it is not a readable HDF5 checkpoint: it starts with neither a csph checksum "
                                    "header nor the HDF5 signature (its first bytes are damaged, or it is another "
                                    "kind of file)")
    try:
        with h5py.File(path, "r") as f:
            attributes = {k: f.attrs.get(k) for k in ("format", "format_version", "csph_version")}
    except Exception as e:  # noqa: BLE001 - h5py reports a damaged file as OSError, KeyError, RuntimeError...
        raise CheckpointError(path, f"it is not a readable HDF5 checkpoint ({type(e).__name__}: {e})") from None
    if attributes["format"] != FORMAT:
        raise CheckpointError(path, f"it is not a csph checkpoint (no checksum header, no format attribute {FORMAT!r})")
    if attributes["format_version"] == FORMAT_VERSION:
        raise CheckpointError(path, "its checksum header (the first bytes of the file) is missing")
    _refuse_version(path, attributes["format_version"], attributes["csph_version"])


def read_checkpoint(path: Path, load: bool = True, verify: bool = True) -> dict:
    """A checkpoint's attributes and (`load`) its arrays, the file checked by verify_checkpoint first
    (`verify`). With load False the attributes come back with "path" and an empty "state"."""
    path = Path(path)
    if verify:
        verify_checkpoint(path)
    try:
        with h5py.File(path, "r") as f:
            out = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
            out["path"] = str(path)
            out["state"] = {name: ds[()] for name, ds in f["state"].items()} if load else {}
            if load and "neighbours" in f:
                out["reference_position"] = f["neighbours/reference_position"][()]
    except Exception as e:  # noqa: BLE001 - only a file that is not csph's own gets here with verify
        raise CheckpointError(path, f"its HDF5 structure cannot be read ({type(e).__name__}: {e})") from None
    return out


def newest_verified(folder: Path, skip: Path | None = None) -> Path | None:
    """The newest checkpoint_*.h5 in `folder`, other than `skip`, that verifies; None when none does."""
    for candidate in sorted(Path(folder).glob("checkpoint_*.h5"), reverse=True):
        if candidate == skip:
            continue
        try:
            verify_checkpoint(candidate)
        except CheckpointError:
            continue
        return candidate
    return None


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


def checkpoint_positions(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """The positions and kinds of a checkpoint's particles (to cut the ranks' boxes from)."""
    with _open(Path(path)) as f:
        n = int(f.attrs["n_owned"])
        return f["state"]["position"][:n], f["state"]["kind"][:n]


def read_neighbour_reference(path: Path) -> np.ndarray | None:
    """The positions the neighbour list was last built at, where the checkpoint holds them (a serial one)."""
    with _open(Path(path)) as f:
        return f["neighbours/reference_position"][()] if "neighbours" in f else None
