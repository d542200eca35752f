"""`csph export-vtk`: every format read back (meshio, h5py, a parser of the raw appended XML) agrees with
the snapshots; blocks, time values, --every, --fields and float32/float64 behave as documented."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import meshio
import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from csph.cli import app
from csph.io.snapshots import read_snapshot
from csph.io.vtk_export import BLOCKS, block_arrays
from tests.helpers import slot_case

runner = CliRunner()


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """The slot inlet over a pool: fluid, walls and reservoirs, with the fluid count growing in time."""
    tmp = tmp_path_factory.mktemp("export")
    data = slot_case()
    data["fluid_blocks"] = [{"min": [0.0, 0.0], "max": [0.04, 0.01]}]
    data["time"] = {"end": 0.02}
    data["output"] = {"every": 0.005}
    case = tmp / "case.yaml"
    case.write_text(yaml.safe_dump(data))
    out = tmp / "run"
    r = runner.invoke(app, ["run", str(case), "-o", str(out), "--no-progress"])
    assert r.exit_code == 0, r.output
    return out


def snapshots(run):
    return [read_snapshot(p) for p in sorted((run / "snapshots").glob("snapshot_*.h5"))]


def read_vtp(path: Path) -> dict:
    """A raw-appended VTK XML PolyData file: {array name: values}, points under "points"."""
    raw = path.read_bytes()
    start = raw.index(b'<AppendedData encoding="raw">_') + len(b'<AppendedData encoding="raw">_')
    header = raw[:start].decode() + "</AppendedData></VTKFile>"
    root = ET.fromstring(header)
    types = {"Float32": "<f4", "Float64": "<f8", "Int64": "<i8"}
    out = {}
    for parent in root.iter():
        for array in parent.findall("DataArray"):
            offset = start + int(array.get("offset"))
            size = int(np.frombuffer(raw[offset:offset + 8], "<u8")[0])
            values = np.frombuffer(raw[offset + 8: offset + 8 + size], types[array.get("type")])
            components = int(array.get("NumberOfComponents", "1"))
            name = "points" if parent.tag == "Points" else array.get("Name")
            out[name] = values.reshape(-1, components) if components > 1 else values
    piece = root.find("PolyData/Piece")
    out["_points_declared"] = int(piece.get("NumberOfPoints"))
    return out


def expected(snap, kind):
    rows = np.flatnonzero(snap["kind"] == kind)
    return {name: snap[name][rows] for name in ("position", "velocity", "density", "pressure", "mass", "id")}


def assert_matches(points, data, want, dim, exact=False):
    tol = dict(rtol=0, atol=0) if exact else dict(rtol=2e-7, atol=0)
    assert np.allclose(points[:, :dim], want["position"], **tol)
    assert np.all(points[:, dim:] == 0)
    assert np.allclose(data["velocity"][:, :dim], want["velocity"], **tol)
    for name in ("density", "pressure", "mass"):
        assert np.allclose(data[name], want[name], **tol), name
    assert np.array_equal(data["id"], want["id"])


def test_vtp_export_matches_the_snapshots_block_by_block(run_dir):
    r = runner.invoke(app, ["export-vtk", str(run_dir)])
    assert r.exit_code == 0, r.output
    folder = run_dir / "vtk" / "vtp"
    snaps = snapshots(run_dir)
    pvd = ET.parse(folder / "run.pvd").getroot()
    entries = pvd.findall("Collection/DataSet")
    assert sorted({float(e.get("timestep")) for e in entries}) == [float(s["time"]) for s in snaps]
    assert {e.get("name") for e in entries} == set(BLOCKS)
    counts = []
    for k, snap in enumerate(snaps):
        for kind, block in enumerate(BLOCKS):
            got = read_vtp(folder / f"{block}_snapshot_{k:06d}.vtp")
            want = expected(snap, kind)
            assert got["_points_declared"] == len(want["id"])
            assert got["points"].dtype == np.float32 and got["TimeValue"][0] == snap["time"]
            assert_matches(got["points"], got, want, 2)
            assert np.array_equal(got["connectivity"], np.arange(len(want["id"])))
        counts.append(int(np.sum(snap["kind"] == 0)))
    assert counts[-1] > counts[0]  # the inlet added fluid: the blocks' sizes change in time


def test_vtu_export_reads_back_with_meshio(run_dir):
    r = runner.invoke(app, ["export-vtk", str(run_dir), "--format", "vtu", "--float64"])
    assert r.exit_code == 0, r.output
    snap = snapshots(run_dir)[-1]
    k = len(snapshots(run_dir)) - 1
    for kind, block in enumerate(BLOCKS):
        mesh = meshio.read(run_dir / "vtk" / "vtu" / f"{block}_snapshot_{k:06d}.vtu")
        assert mesh.points.dtype == np.float64
        assert_matches(mesh.points, mesh.point_data, expected(snap, kind), 2, exact=True)
        assert sum(len(c.data) for c in mesh.cells) == len(mesh.points)  # one vertex cell per particle


def test_vtkhdf_export_is_one_temporal_file_per_block(run_dir):
    r = runner.invoke(app, ["export-vtk", str(run_dir), "--format", "vtkhdf"])
    assert r.exit_code == 0, r.output
    snaps = snapshots(run_dir)
    for kind, block in enumerate(BLOCKS):
        with h5py.File(run_dir / "vtk" / "vtkhdf" / f"{block}.vtkhdf", "r") as f:
            root = f["VTKHDF"]
            assert root.attrs["Type"] == b"PolyData" and list(root.attrs["Version"]) == [2, 0]
            steps = root["Steps"]
            assert steps.attrs["NSteps"] == len(snaps)
            assert np.array_equal(steps["Values"][()], [s["time"] for s in snaps])
            assert root["PointData/pressure"].attrs["unit"] == "Pa"
            for k, snap in enumerate(snaps):
                start, n = int(steps["PointOffsets"][k]), int(root["NumberOfPoints"][k])
                assert int(steps["PointDataOffsets/pressure"][k]) == start
                data = {name: root[f"PointData/{name}"][start:start + n] for name in root["PointData"]}
                assert_matches(root["Points"][start:start + n], data, expected(snap, kind), 2)
                assert int(root["Vertices/NumberOfCells"][k]) == n
                cell0 = int(steps["CellOffsets"][k, 0])
                assert np.array_equal(root["Vertices/Connectivity"][cell0:cell0 + n], np.arange(n))
                assert np.array_equal(root["Vertices/Offsets"][cell0 + k: cell0 + k + n + 1], np.arange(n + 1))


def test_every_and_fields_choose_what_is_written(run_dir, tmp_path):
    r = runner.invoke(app, ["export-vtk", str(run_dir), "--every", "3", "--fields", "velocity,pressure",
                            "-o", str(tmp_path)])
    assert r.exit_code == 0, r.output
    files = sorted(p.name for p in (tmp_path / "vtp").glob("fluid_*.vtp"))
    assert files == ["fluid_snapshot_000000.vtp", "fluid_snapshot_000003.vtp", "fluid_snapshot_000004.vtp"]
    got = read_vtp(tmp_path / "vtp" / files[0])
    assert set(got) == {"points", "velocity", "pressure", "connectivity", "offsets", "TimeValue", "_points_declared"}
    one = runner.invoke(app, ["export-vtk", str(run_dir / "snapshots" / "snapshot_000002.h5"), "-o", str(tmp_path)])
    assert one.exit_code == 0, one.output
    assert (tmp_path / "vtp" / "snapshot_000002.pvd").is_file()


@pytest.mark.parametrize("args,message", [
    (["--format", "xdmf"], "--format: expected one of vtp, vtu, vtkhdf"),
    (["--fields", "velocity,temperature"], "--fields: temperature is not a snapshot field; the fields are id, "
                                           "velocity, density, pressure, mass, polymer_stress"),
    (["--fields", "tau_xy"], "e.g. --fields velocity,pressure"),
    # a field this (Newtonian) run's snapshots do not hold is refused, not left out of the export unsaid
    (["--fields", "velocity,polymer_stress"], "--fields: polymer_stress is not in this run's snapshots (the fluid "
                                              "is Newtonian: there is no polymer stress); they hold id, velocity, "
                                              "density, pressure, mass; leave it out of --fields"),
])
def test_bad_options_are_refused_with_the_choices(run_dir, args, message, tmp_path):
    r = runner.invoke(app, ["export-vtk", str(run_dir), "-o", str(tmp_path / "vtk")] + args)
    assert r.exit_code == 2 and message in r.stderr and "Traceback" not in r.output
    assert "\n" not in r.stderr.strip() and not (tmp_path / "vtk").exists()


def test_a_folder_that_is_not_a_run_is_refused(tmp_path):
    r = runner.invoke(app, ["export-vtk", str(tmp_path)])
    assert r.exit_code == 2 and "holds no snapshots" in r.output
    (tmp_path / "snapshots").mkdir()
    (tmp_path / "snapshots" / "snapshot_000000.h5").write_bytes(b"truncated")
    r = runner.invoke(app, ["export-vtk", str(tmp_path)])
    assert r.exit_code == 2 and "not a readable csph snapshot" in r.output


@pytest.mark.parametrize("dim", [2, 3])
def test_polymer_stress_becomes_vtk_symmetric_tensors_per_mode(dim):
    """csph stores 3D (xx, yy, zz, xy, xz, yz) and 2D (xx, yy, xy, zz); VTK wants XX, YY, ZZ, XY, YZ, XZ."""
    comps = 6 if dim == 3 else 4
    stress = np.arange(2 * 2 * comps, dtype=float).reshape(2, 2, comps) + 1.0
    snap = {"position": np.zeros((2, dim)), "kind": np.array([0, 0]), "polymer_stress": stress}
    data = block_arrays(snap, ["polymer_stress"], np.float64)["fluid"][1]
    assert set(data) == {"polymer_stress_mode0", "polymer_stress_mode1"}
    t = stress[1, 1]
    if dim == 3:
        want = [t[0], t[1], t[2], t[3], t[5], t[4]]
    else:
        want = [t[0], t[1], t[3], t[2], 0.0, 0.0]
    assert np.array_equal(data["polymer_stress_mode1"][1], want)


def test_export_replaces_only_a_format_folder_it_wrote(run_dir, tmp_path):
    out = tmp_path / "mine"
    (out / "vtp").mkdir(parents=True)
    (out / "vtp" / "notes.txt").write_text("mine")
    r = runner.invoke(app, ["export-vtk", str(run_dir), "-o", str(out)])
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output and "csph export-vtk writes only into an empty folder" in r.stderr
    assert [p.name for p in (out / "vtp").iterdir()] == ["notes.txt"]
    # its own folder it rewrites whole
    assert runner.invoke(app, ["export-vtk", str(run_dir), "-o", str(tmp_path / "own")]).exit_code == 0
    (tmp_path / "own" / "vtp" / "stale.vtp").write_text("an earlier export")
    assert runner.invoke(app, ["export-vtk", str(run_dir), "-o", str(tmp_path / "own")]).exit_code == 0
    assert not (tmp_path / "own" / "vtp" / "stale.vtp").exists()
