"""Read a `csph export-vtk` result back with VTK's own readers and compare it with the snapshots.

The tests read the exports with meshio, h5py and a small parser of their own; this script is the
independent check that VTK (what ParaView is built on) reads them too. It needs the `vtk` wheel, which
csph does not depend on, in any Python with h5py and numpy:

    python -m venv /tmp/vtkenv && /tmp/vtkenv/bin/pip install vtk h5py numpy
    csph export-vtk RUN --format vtp && csph export-vtk RUN --format vtu && csph export-vtk RUN --format vtkhdf
    /tmp/vtkenv/bin/python studies/check_vtk_export.py RUN

It prints one line per format and exits 1 on the first disagreement.
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np
import vtk
from vtk.util.numpy_support import vtk_to_numpy

BLOCKS = ("fluid", "walls", "reservoirs")


def snapshot(path: Path) -> dict:
    with h5py.File(path, "r") as f:
        out = {k: v[()] for k, v in f["particles"].items()}
        out["time"] = float(f.attrs["time"])
    return out


def compare(dataset, snap: dict, kind: int, label: str) -> None:
    rows = np.flatnonzero(snap["kind"] == kind)
    n = dataset.GetNumberOfPoints()
    if n != len(rows):
        sys.exit(f"{label}: {n} points, the snapshot has {len(rows)}")
    if n == 0:
        return
    if dataset.GetNumberOfCells() != n:
        sys.exit(f"{label}: {dataset.GetNumberOfCells()} cells for {n} points (one vertex each expected)")
    points = vtk_to_numpy(dataset.GetPoints().GetData())
    dim = snap["position"].shape[1]
    pd = dataset.GetPointData()
    checks = {"points": (points[:, :dim], snap["position"][rows]),
              "id": (vtk_to_numpy(pd.GetArray("id")), snap["id"][rows]),
              "velocity": (vtk_to_numpy(pd.GetArray("velocity"))[:, :dim], snap["velocity"][rows]),
              "pressure": (vtk_to_numpy(pd.GetArray("pressure")), snap["pressure"][rows])}
    for name, (got, want) in checks.items():
        if not np.allclose(got, want, rtol=1e-6, atol=1e-6 * (np.abs(want).max() + 1e-300)):
            sys.exit(f"{label}: {name} differs from the snapshot")


def main(run: Path) -> None:
    snaps = [snapshot(p) for p in sorted((run / "snapshots").glob("snapshot_*.h5"))]
    # vtp and vtu: each file with its XML reader, and the .pvd's entries
    for fmt, reader_type in (("vtp", vtk.vtkXMLPolyDataReader), ("vtu", vtk.vtkXMLUnstructuredGridReader)):
        folder = run / "vtk" / fmt
        if not folder.is_dir():
            print(f"{fmt}: not exported, skipped")
            continue
        for k, snap in enumerate(snaps):
            for kind, block in enumerate(BLOCKS):
                file = folder / f"{block}_snapshot_{k:06d}.{fmt}"
                if not file.exists():
                    if np.any(snap["kind"] == kind):
                        sys.exit(f"{fmt}: {file.name} missing")
                    continue
                reader = reader_type()
                reader.SetFileName(str(file))
                reader.Update()
                compare(reader.GetOutput(), snap, kind, f"{fmt} {file.name}")
        # VTK has no .pvd reader (ParaView's vtkPVDReader is not in the wheel): check what it would read
        pvd = next(folder.glob("*.pvd"))
        entries = ET.parse(pvd).getroot().find("Collection").findall("DataSet")
        times = sorted({float(e.get("timestep")) for e in entries})
        if not np.allclose(times, [s["time"] for s in snaps]):
            sys.exit(f"{fmt}: the .pvd's time steps {times} are not the snapshot times")
        for e in entries:
            if not (folder / e.get("file")).is_file() or BLOCKS[int(e.get("part"))] != e.get("name"):
                sys.exit(f"{fmt}: the .pvd entry {e.attrib} names no file or the wrong block")
        print(f"{fmt}: {len(snaps)} snapshots read by VTK {vtk.vtkVersion.GetVTKVersion()}, points and fields "
              f"match; the .pvd lists {len(times)} time steps")
    folder = run / "vtk" / "vtkhdf"
    if folder.is_dir():
        for kind, block in enumerate(BLOCKS):
            file = folder / f"{block}.vtkhdf"
            if not file.exists():
                continue
            reader = vtk.vtkHDFReader()
            reader.SetFileName(str(file))
            reader.UpdateInformation()
            if reader.GetNumberOfSteps() != len(snaps):
                sys.exit(f"vtkhdf {file.name}: {reader.GetNumberOfSteps()} steps, {len(snaps)} snapshots")
            for k, snap in enumerate(snaps):
                reader.SetStep(k)
                reader.Update()
                if abs(reader.GetTimeValue() - snap["time"]) > 1e-12:
                    sys.exit(f"vtkhdf {file.name}: step {k} at t = {reader.GetTimeValue()}, snapshot {snap['time']}")
                compare(reader.GetOutput(), snap, kind, f"vtkhdf {file.name} step {k}")
        print(f"vtkhdf: {len(snaps)} steps per block read by VTK's vtkHDFReader; points and fields match")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
