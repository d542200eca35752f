"""`csph export-vtk`: a run's snapshots as a ParaView time series (layout in docs/output-format.md).

Three formats, one set of blocks (fluid, walls, reservoirs: each particle kind its own block):

- ``vtp``: VTK XML PolyData with raw appended binary data, one file per block and snapshot, and a
  ``.pvd`` collection naming each block as a ``part``. Readable by every ParaView and VisIt; the fastest
  to write (no encoding, no compression).
- ``vtu``: VTK XML UnstructuredGrid written by meshio (zlib-compressed, base64 inline), one file per block
  and snapshot, with the same ``.pvd`` collection.
- ``vtkhdf``: one temporal VTKHDF PolyData file per block (``fluid.vtkhdf``...), written with h5py,
  gzip level 1 with shuffle. Needs ParaView 5.12 or later; one file per block holds every step.

Field names are the snapshot's, in the same SI units. Vectors get three components (z = 0 in 2D), as
ParaView expects; the polymer stress becomes a symmetric tensor per mode in VTK's component order
(XX, YY, ZZ, XY, YZ, XZ).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np

from csph.errors import CsphError
from csph.io.output import claim_folder
from csph.io.snapshots import OPTIONAL_FIELDS, SNAPSHOT_FIELDS, read_snapshot
from csph.sph.kinds import FLUID, RESERVE, WALL

BLOCKS = ("fluid", "walls", "reservoirs")  # block k holds the particles of kind BLOCK_KINDS[k]
BLOCK_KINDS = (FLUID, WALL, RESERVE)
FORMATS = ("vtp", "vtu", "vtkhdf")
# what can be exported; position is always the points, kind is the block
EXPORTABLE = tuple(n for n in list(SNAPSHOT_FIELDS) + list(OPTIONAL_FIELDS) if n not in ("position", "kind"))
UNITS = {name: unit for name, (unit, _) in {**SNAPSHOT_FIELDS, **OPTIONAL_FIELDS}.items()}


def snapshot_files(source: Path, every: int = 1) -> list[Path]:
    """The snapshots to export: every Nth of RUN/snapshots (the last always among them), or the one file."""
    source = Path(source)
    if source.is_file():
        return [source]
    if not source.is_dir():
        raise CsphError(f"export-vtk: {source} does not exist; give a run folder that `csph run` wrote, or a "
                        f"snapshot file")
    files = sorted((source / "snapshots").glob("snapshot_*.h5"))
    if not files:
        raise CsphError(f"export-vtk: {source} holds no snapshots (no snapshots/snapshot_*.h5); give the folder "
                        f"`csph run` wrote")
    chosen = files[::every]
    if chosen[-1] != files[-1]:
        chosen.append(files[-1])
    return chosen


def _tensor_vtk_order(stress: np.ndarray, dim: int) -> np.ndarray:
    """(n, components) polymer stress of one mode to VTK's symmetric order XX, YY, ZZ, XY, YZ, XZ."""
    n = len(stress)
    out = np.zeros((n, 6), dtype=stress.dtype)
    if dim == 3:  # csph: xx, yy, zz, xy, xz, yz
        out[:, 0], out[:, 1], out[:, 2] = stress[:, 0], stress[:, 1], stress[:, 2]
        out[:, 3], out[:, 4], out[:, 5] = stress[:, 3], stress[:, 5], stress[:, 4]
    else:  # csph 2D: xx, yy, xy, zz
        out[:, 0], out[:, 1], out[:, 2], out[:, 3] = stress[:, 0], stress[:, 1], stress[:, 3], stress[:, 2]
    return out


def block_arrays(snap: dict, fields, float_type) -> dict[str, tuple[np.ndarray, dict[str, np.ndarray]]]:
    """Per block: (points (n, 3), {field name: values}) in the export's types."""
    dim = snap["position"].shape[1]
    out = {}
    for k, block in zip(BLOCK_KINDS, BLOCKS):
        rows = np.flatnonzero(snap["kind"] == k)
        points = np.zeros((len(rows), 3), dtype=float_type)
        points[:, :dim] = snap["position"][rows]
        data = {}
        for name in fields:
            if name not in snap:
                continue
            values = snap[name][rows]
            if name == "id":
                data[name] = values.astype(np.int64)
            elif name == "polymer_stress":
                modes = values.shape[1]
                for m in range(modes):
                    label = name if modes == 1 else f"{name}_mode{m}"
                    data[label] = _tensor_vtk_order(values[:, m], dim).astype(float_type)
            elif values.ndim == 2:  # a vector: three components, as ParaView expects
                padded = np.zeros((len(rows), 3), dtype=float_type)
                padded[:, :dim] = values
                data[name] = padded
            else:
                data[name] = values.astype(float_type)
        out[block] = (points, data)
    return out


_VTK_TYPES = {np.dtype(np.float32): "Float32", np.dtype(np.float64): "Float64", np.dtype(np.int64): "Int64"}


def write_vtp(path: Path, points: np.ndarray, data: dict[str, np.ndarray], time: float) -> None:
    """VTK XML PolyData, raw appended (UInt64 block headers): points, one vertex cell per point, point data."""
    n = len(points)
    arrays = []  # (parent tag, attributes, array)

    def add(parent, array, **attrs):
        arrays.append((parent, attrs, np.ascontiguousarray(array)))

    add("FieldData", np.array([time], dtype=np.float64), Name="TimeValue")
    for name, values in data.items():
        add("PointData", values, Name=name, NumberOfComponents=str(1 if values.ndim == 1 else values.shape[1]))
    add("Points", points, NumberOfComponents="3")
    add("Verts", np.arange(n, dtype=np.int64), Name="connectivity")
    add("Verts", np.arange(1, n + 1, dtype=np.int64), Name="offsets")

    root = ET.Element("VTKFile", type="PolyData", version="1.0", byte_order="LittleEndian", header_type="UInt64")
    poly = ET.SubElement(root, "PolyData")
    field_data = ET.SubElement(poly, "FieldData")
    piece = ET.SubElement(poly, "Piece", NumberOfPoints=str(n), NumberOfVerts=str(n), NumberOfLines="0",
                          NumberOfStrips="0", NumberOfPolys="0")
    parents = {"FieldData": field_data}
    point_attrs = {}
    if "velocity" in data:
        point_attrs["Vectors"] = "velocity"
    if "density" in data:
        point_attrs["Scalars"] = "density"
    parents["PointData"] = ET.SubElement(piece, "PointData", **point_attrs)
    parents["Points"] = ET.SubElement(piece, "Points")
    parents["Verts"] = ET.SubElement(piece, "Verts")
    offset = 0
    blobs = []
    for parent, attrs, array in arrays:
        element = ET.SubElement(parents[parent], "DataArray", type=_VTK_TYPES[array.dtype], format="appended",
                                offset=str(offset), **attrs)
        if parent == "FieldData":
            element.set("NumberOfTuples", "1")
        raw = array.astype(array.dtype.newbyteorder("<"), copy=False).tobytes()
        blobs.append(np.uint64(len(raw)).tobytes() + raw)
        offset += len(blobs[-1])
    head = ET.tostring(root, encoding="unicode")
    closing = "</VTKFile>"
    assert head.endswith(closing)
    with open(path, "wb") as f:
        f.write(b'<?xml version="1.0"?>\n')
        f.write(head[: -len(closing)].encode())
        f.write(b'<AppendedData encoding="raw">_')
        for blob in blobs:
            f.write(blob)
        f.write(b"</AppendedData>" + closing.encode() + b"\n")


def write_vtu(path: Path, points: np.ndarray, data: dict[str, np.ndarray]) -> None:
    import meshio

    cells = [("vertex", np.arange(len(points), dtype=np.int64)[:, None])] if len(points) else []
    meshio.write(str(path), meshio.Mesh(points, cells, point_data=data), file_format="vtu")


def write_pvd(path: Path, entries: list[tuple[float, int, str, str]]) -> None:
    """A VTK collection: (time, part, block name, file relative to the .pvd) per data set."""
    root = ET.Element("VTKFile", type="Collection", version="1.0", byte_order="LittleEndian")
    collection = ET.SubElement(root, "Collection")
    for time, part, name, file in entries:
        ET.SubElement(collection, "DataSet", timestep=repr(float(time)), group="", part=str(part), name=name,
                      file=file)
    ET.indent(root)
    path.write_text('<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n")


class VtkHdfWriter:
    """One temporal VTKHDF PolyData file (VTKHDF 2.0 layout), appended one step at a time; the step count
    (Steps/NSteps) goes up only once a step's datasets are complete."""

    TOPOLOGIES = ("Vertices", "Lines", "Polygons", "Strips")

    def __init__(self, path: Path, units: dict[str, str]):
        self.file = h5py.File(path, "w")
        self.units = units
        root = self.file.create_group("VTKHDF")
        root.attrs["Version"] = np.array([2, 0], dtype=np.int64)
        root.attrs.create("Type", np.bytes_("PolyData"))
        self.root = root
        self.steps = root.create_group("Steps")
        self.steps.attrs["NSteps"] = 0
        self.points_before = 0
        self.cells_before = 0

    def _append(self, group, name: str, values, dtype):
        values = np.asarray(values, dtype=dtype)
        if name not in group:
            shape = (0,) + values.shape[1:]
            chunk = (max(1, min(max(len(values), 1), 25_000)),) + values.shape[1:]
            compress = dict(compression="gzip", compression_opts=1, shuffle=True) if values.ndim and len(values) > 64 else {}
            group.create_dataset(name, shape=shape, maxshape=(None,) + values.shape[1:], dtype=dtype, chunks=chunk,
                                 **compress)
        ds = group[name]
        start = ds.shape[0]
        ds.resize(start + len(values), axis=0)
        if len(values):
            ds[start:] = values
        return ds

    def write_step(self, time: float, points: np.ndarray, data: dict[str, np.ndarray]) -> None:
        n = len(points)
        root, steps = self.root, self.steps
        self._append(root, "NumberOfPoints", [n], np.int64)
        self._append(root, "Points", points, points.dtype)
        point_data = root.require_group("PointData")
        offsets = steps.require_group("PointDataOffsets")
        for name, values in data.items():
            ds = self._append(point_data, name, values, values.dtype)
            base = name.split("_mode")[0]
            if base in self.units:
                ds.attrs["unit"] = self.units[base]
            self._append(offsets, name, [self.points_before], np.int64)
        for topology in self.TOPOLOGIES:
            group = root.require_group(topology)
            count = n if topology == "Vertices" else 0
            self._append(group, "NumberOfCells", [count], np.int64)
            self._append(group, "NumberOfConnectivityIds", [count], np.int64)
            self._append(group, "Offsets", np.arange(count + 1), np.int64)
            self._append(group, "Connectivity", np.arange(count), np.int64)
        k = int(steps.attrs["NSteps"])
        self._append(steps, "Values", [time], np.float64)
        self._append(steps, "PointOffsets", [self.points_before], np.int64)
        self._append(steps, "PartOffsets", [k], np.int64)
        self._append(steps, "NumberOfParts", [1], np.int64)
        self._append(steps, "CellOffsets", [[self.cells_before, 0, 0, 0]], np.int64)
        self._append(steps, "ConnectivityIdOffsets", [[self.cells_before, 0, 0, 0]], np.int64)
        steps.require_group("CellDataOffsets")
        steps.require_group("FieldDataOffsets")
        self.points_before += n
        self.cells_before += n
        steps.attrs["NSteps"] = k + 1
        self.file.flush()

    def close(self) -> None:
        self.file.close()


def export_vtk(source: Path, output: Path | None = None, every: int = 1, fields=None, fmt: str = "vtp",
               float64: bool = False) -> tuple[Path, int]:
    """Export snapshots of a run (or one snapshot file) into `output` (default RUN/vtk); returns
    (the file to open in ParaView, how many snapshots)."""
    if fmt not in FORMATS:
        raise CsphError(f"--format: expected one of {', '.join(FORMATS)} (got {fmt!r})")
    files = snapshot_files(source, every)
    source = Path(source)
    run_dir = source if source.is_dir() else source.parent
    if run_dir.name == "snapshots":
        run_dir = run_dir.parent
    if fields:
        _check_fields(fields, files[0])
    fields = list(fields) if fields else list(EXPORTABLE)
    float_type = np.float64 if float64 else np.float32
    out = Path(output) if output is not None else run_dir / "vtk"
    stem = files[0].stem if source.is_file() else run_dir.name or "run"
    try:
        out.mkdir(parents=True, exist_ok=True)
        target = out / fmt
        # the export's own folder: derived data, rewritten whole; a folder of that name that the export
        # did not write is refused
        claim_folder(target, "export", "export-vtk", empty=True)
    except OSError as e:
        raise CsphError(f"export-vtk: cannot write into {out} ({e.strerror}); give a writable folder with "
                        f"--output") from None
    try:
        if fmt == "vtkhdf":
            return _export_vtkhdf(files, target, fields, float_type), len(files)
        return _export_xml(files, target, fields, float_type, fmt, stem), len(files)
    except OSError as e:
        raise CsphError(f"export-vtk: writing into {target} failed ({e}); check the free space and "
                        f"permissions there") from None


def _check_fields(fields, first: Path) -> None:
    """Refuse a --fields name that is no snapshot field, or one that this run's snapshots (the first of
    them) do not hold, naming what there is."""
    unknown = [f for f in fields if f not in EXPORTABLE]
    if unknown:
        verb = "is not a snapshot field" if len(unknown) == 1 else "are not snapshot fields"
        raise CsphError(f"--fields: {', '.join(unknown)} {verb}; the fields are {', '.join(EXPORTABLE)} (the "
                        f"position is always exported as the points; polymer_stress holds every polymer mode's "
                        f"stress, written as polymer_stress_mode0, polymer_stress_mode1, ... with several "
                        f"modes); give some of them comma-separated, e.g. --fields velocity,pressure")
    try:
        with h5py.File(first, "r") as f:
            held = [n for n in EXPORTABLE if n in f["particles"]]
    except (OSError, KeyError):
        return  # an unreadable snapshot is reported when it is read
    missing = [f for f in fields if f not in held]
    if missing:
        why = " (the fluid is Newtonian: there is no polymer stress)" if "polymer_stress" in missing else ""
        verb = "is" if len(missing) == 1 else "are"
        raise CsphError(f"--fields: {', '.join(missing)} {verb} not in this run's snapshots{why}; they hold "
                        f"{', '.join(held)}; leave {'it' if len(missing) == 1 else 'them'} out of --fields")


def _read(path: Path) -> dict:
    try:
        return read_snapshot(path)
    except (OSError, KeyError) as e:
        raise CsphError(f"export-vtk: {path} is not a readable csph snapshot ({e}); it may be truncated, give "
                        f"--every or remove it") from None


def _export_xml(files, target: Path, fields, float_type, fmt: str, stem: str) -> Path:
    entries = []
    present = set()
    for path in files:
        snap = _read(path)
        arrays = block_arrays(snap, fields, float_type)
        for k, block in enumerate(BLOCKS):
            points, data = arrays[block]
            if len(points) == 0 and block != "fluid":
                continue
            present.add(block)
            name = f"{block}_{path.stem}.{fmt}"
            if fmt == "vtp":
                write_vtp(target / name, points, data, float(snap["time"]))
            else:
                write_vtu(target / name, points, data)
            entries.append((float(snap["time"]), k, block, name))
    pvd = target / f"{stem}.pvd"
    write_pvd(pvd, entries)
    return pvd


def _export_vtkhdf(files, target: Path, fields, float_type) -> Path:
    # a block is a file when it holds particles at some step (reserves come and go with the inlets);
    # the fluid always is, so that there is a file to open
    present = _kinds_present(files) | {FLUID}
    writers: dict[str, VtkHdfWriter] = {}
    try:
        for k, block in zip(BLOCK_KINDS, BLOCKS):
            if k in present:
                writers[block] = VtkHdfWriter(target / f"{block}.vtkhdf", UNITS)
        for path in files:
            snap = _read(path)
            arrays = block_arrays(snap, fields, float_type)
            for block, writer in writers.items():
                points, data = arrays[block]
                writer.write_step(float(snap["time"]), points, data)
    finally:
        for writer in writers.values():
            writer.close()
    return target / "fluid.vtkhdf"


def _kinds_present(files) -> set[int]:
    """The particle kinds any of the snapshots holds (one read of each file's kinds)."""
    kinds: set[int] = set()
    for path in files:
        try:
            with h5py.File(path, "r") as f:
                kinds.update(int(k) for k in np.unique(f["particles/kind"][()]))
        except (OSError, KeyError):
            _read(path)  # the same message as any other unreadable snapshot
    return kinds
