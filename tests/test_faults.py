"""Bad input, tried: damaged, changed and foreign checkpoints, restarts into what is not a run, a full and
a read-only output folder, malformed YAML and junk values anywhere in a case. Each ends with exit code 2
and a message, never a traceback, and never a lost or damaged earlier file."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from csph.cli import app
from csph.io.checkpoint import FORMAT_VERSION, WRITER_MPIO, read_checkpoint
from csph.io.snapshots import read_snapshot
from tests.helpers import slot_case

runner = CliRunner()
ROOT = Path(__file__).resolve().parents[1]


def case_file(folder: Path, end: float, **output) -> Path:
    data = slot_case()
    data["fluid_blocks"] = [{"min": [0.0, 0.0], "max": [0.04, 0.01]}]
    data["time"] = {"end": end}
    data["output"] = {"every": 0.001, **output}
    path = folder / "case.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def clean_failure(result, *phrases):
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output and result.exception is None or isinstance(result.exception, SystemExit)
    for phrase in phrases:
        assert phrase in result.output, (phrase, result.output)


@pytest.fixture(scope="module")
def run_with_checkpoints(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("faults")
    case = case_file(tmp, 0.003, checkpoint_every=0.001, checkpoints_kept=3)
    out = tmp / "run"
    r = runner.invoke(app, ["run", str(case), "-o", str(out), "--no-progress"])
    assert r.exit_code == 0, r.output
    return out


def copy_run(run: Path, where: Path) -> Path:
    target = where / "run"
    shutil.copytree(run, target)
    return target


def test_a_truncated_latest_checkpoint_is_refused_naming_the_last_valid_one(run_with_checkpoints, tmp_path):
    run = copy_run(run_with_checkpoints, tmp_path)
    checkpoints = sorted((run / "checkpoints").glob("checkpoint_*.h5"))
    assert len(checkpoints) == 3
    raw = checkpoints[-1].read_bytes()
    checkpoints[-1].write_bytes(raw[: len(raw) // 2])
    earlier = checkpoints[-2].read_bytes()
    r = runner.invoke(app, ["restart", str(run), "--set", "time.end=0.004", "--no-progress"])
    clean_failure(r, checkpoints[-1].name, f"The newest checkpoint of this run that verifies is {checkpoints[-2]}")
    assert checkpoints[-2].read_bytes() == earlier
    info = runner.invoke(app, ["info", str(run)])
    assert info.exit_code == 0 and "DAMAGED" in info.output and f"csph restart {checkpoints[-2]}" in info.output
    r = runner.invoke(app, ["restart", str(checkpoints[-2]), "--set", "time.end=0.004", "--no-progress"])
    assert r.exit_code == 0, r.output


def test_a_flipped_value_is_caught_by_its_checksum(run_with_checkpoints, tmp_path):
    run = copy_run(run_with_checkpoints, tmp_path)
    latest = sorted((run / "checkpoints").glob("checkpoint_*.h5"))[-1]
    with h5py.File(latest, "r+") as f:
        f["state/density"][3] += 1e-9
    r = runner.invoke(app, ["restart", str(run), "--set", "time.end=0.004"])
    clean_failure(r, "dataset state/density does not match its checksum",
                  "The newest checkpoint of this run that verifies is")


def test_a_checkpoint_of_an_older_format_is_refused_naming_its_version(run_with_checkpoints, tmp_path):
    """A format-1 checkpoint: HDF5 from its first byte (no checksum header), its version in its attributes."""
    run = copy_run(run_with_checkpoints, tmp_path)
    latest = sorted((run / "checkpoints").glob("checkpoint_*.h5"))[-1]
    with h5py.File(latest, "w") as f:
        f.attrs.update({"format": "csph-checkpoint", "format_version": 1, "csph_version": "0.1.0"})
        f["state/position"] = np.zeros((4, 2))
    r = runner.invoke(app, ["restart", str(run), "--set", "time.end=0.004"])
    clean_failure(r, f"{latest} has checkpoint format 1, written by csph 0.1.0",
                  f"reads format {FORMAT_VERSION} only", "with the csph version that wrote it")
    info = runner.invoke(app, ["info", str(run)])
    assert info.exit_code == 0 and f"{latest.name}: OTHER FORMAT: checkpoint format 1" in info.output


def test_restarts_from_what_is_not_a_run_are_refused(run_with_checkpoints, tmp_path):
    clean_failure(runner.invoke(app, ["restart", str(tmp_path)]), "is not a run folder with checkpoints")
    clean_failure(runner.invoke(app, ["restart", str(tmp_path / "nowhere")]), "does not exist")
    loose = tmp_path / "loose.h5"
    shutil.copy(sorted((run_with_checkpoints / "checkpoints").glob("*.h5"))[-1], loose)
    clean_failure(runner.invoke(app, ["restart", str(loose)]), "is not in the checkpoints folder of a run folder")
    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "case.yaml").write_text("name: x\n")
    (tmp_path / "checkpoints" / "checkpoint_000000001.h5").write_text("not hdf5")
    clean_failure(runner.invoke(app, ["restart", str(tmp_path)]), "not a readable HDF5 checkpoint",
                  f"No other checkpoint in {tmp_path / 'checkpoints'} verifies")
    clean_failure(runner.invoke(app, ["info", str(tmp_path / "nowhere")]), "not a csph run folder")


# ---------------------------------------------------------------------------------------------
# every byte of a checkpoint is checksummed: a changed attribute, dataset or structure is refused

METADATA = "its HDF5 metadata does not match its checksum: an attribute (the time, step or time step"


def checkpoints_of(run: Path) -> list[Path]:
    return sorted((run / "checkpoints").glob("checkpoint_*.h5"))


def refused_with(run: Path, *phrases) -> None:
    """A restart of `run` (its latest checkpoint) is refused, naming the newest one that verifies."""
    earlier = checkpoints_of(run)[-2]
    r = runner.invoke(app, ["restart", str(run), "--set", "time.end=0.004", "--no-progress"])
    clean_failure(r, f"restart: {checkpoints_of(run)[-1]} does not verify: ", *phrases,
                  f"The newest checkpoint of this run that verifies is {earlier}; continue from it with: "
                  f"csph restart {earlier}")


def test_a_changed_sound_speed_in_the_stored_case_is_refused(run_with_checkpoints, tmp_path):
    run = copy_run(run_with_checkpoints, tmp_path)
    with h5py.File(checkpoints_of(run)[-1], "r+") as f:
        case_yaml = f.attrs["case_yaml"]
        assert case_yaml.count("sound_speed: 20.0") == 1
        f.attrs["case_yaml"] = case_yaml.replace("sound_speed: 20.0", "sound_speed: 97.0")
    refused_with(run, METADATA)


def test_one_flipped_bit_of_the_stored_time_is_refused(run_with_checkpoints, tmp_path):
    run = copy_run(run_with_checkpoints, tmp_path)
    with h5py.File(checkpoints_of(run)[-1], "r+") as f:
        time = np.float64(f.attrs["time"])
        f.attrs["time"] = (time.view(np.uint64) ^ np.uint64(1)).view(np.float64)  # its last bit
        assert f.attrs["time"] != time and f.attrs["time"].dtype == np.float64
    refused_with(run, METADATA)


def _changed(name: str, value):
    """`value` of attribute `name` changed, keeping its type: what a flipped bit or an edit would leave."""
    if name in ("integrator", "inflow"):
        import json

        state = json.loads(value)
        if name == "integrator":
            state["umax"] *= 2.0
        else:
            state["states"][0]["advanced"] += 1e-3
        return json.dumps(state)
    changed = {"format": "csph-checkpoinu", "csph_version": "9.9.9", "writer": WRITER_MPIO}
    if name in changed:
        return changed[name]
    return value + (1 if np.issubdtype(np.asarray(value).dtype, np.integer) else 1e-6)


@pytest.mark.parametrize("name", ["step", "dt", "integrator", "inflow", "n_owned", "ranks", "snapshot_index",
                                  "wall_seconds", "csph_version", "writer", "format", "format_version"])
def test_each_restart_attribute_changed_is_refused(run_with_checkpoints, tmp_path, name):
    run = copy_run(run_with_checkpoints, tmp_path)
    with h5py.File(checkpoints_of(run)[-1], "r+") as f:
        f.attrs[name] = _changed(name, f.attrs[name])
    refused_with(run, METADATA)


def _alter(f, how: str) -> None:
    if how == "attribute removed":
        del f.attrs["inflow"]
    elif how == "attribute added":
        f.attrs["extra"] = 1.0
    elif how == "dataset removed":
        del f["state/pressure"]
    elif how == "dataset added":
        f["state/extra"] = np.zeros(3)
    elif how == "dataset reshaped":  # the same bytes as another shape
        position = f["state/position"][()]
        del f["state/position"]
        f["state/position"] = position.reshape(-1)
    elif how == "dataset retyped":  # the same bytes as another type
        kind = f["state/kind"][()]
        del f["state/kind"]
        f["state/kind"] = kind.view(np.uint8)


@pytest.mark.parametrize("how", ["attribute removed", "attribute added", "dataset removed", "dataset added",
                                 "dataset reshaped", "dataset retyped"])
def test_a_removed_added_reshaped_or_retyped_item_is_refused(run_with_checkpoints, tmp_path, how):
    run = copy_run(run_with_checkpoints, tmp_path)
    with h5py.File(checkpoints_of(run)[-1], "r+") as f:
        _alter(f, how)
    refused_with(run, METADATA)


def _flip_bytes(path: Path, seed: int, within_metadata: bool, count: int = 16) -> None:
    """XOR `count` bytes, drawn with `seed`, anywhere in the file or only outside the datasets' data (the
    checksum header, the HDF5 superblock, object headers and attributes)."""
    raw = bytearray(path.read_bytes())
    data = np.zeros(len(raw), dtype=bool)
    if within_metadata:
        with h5py.File(path, "r") as f:
            def mark(name, item):
                if isinstance(item, h5py.Dataset) and item.id.get_storage_size():
                    data[item.id.get_offset(): item.id.get_offset() + item.id.get_storage_size()] = True
            f.visititems(mark)
    rng = np.random.default_rng(seed)
    for position in rng.choice(np.flatnonzero(~data), count, replace=False):
        raw[position] ^= int(rng.integers(1, 256))
    path.write_bytes(bytes(raw))


@pytest.mark.parametrize("within_metadata", [False, True], ids=["anywhere", "outside-the-data"])
@pytest.mark.parametrize("seed", range(4))
def test_sixteen_flipped_bytes_are_refused_naming_the_newest_checkpoint_that_verifies(
        run_with_checkpoints, tmp_path, seed, within_metadata):
    run = copy_run(run_with_checkpoints, tmp_path)
    _flip_bytes(checkpoints_of(run)[-1], seed, within_metadata)
    refused_with(run)
    info = runner.invoke(app, ["info", str(run)])
    assert info.exit_code == 0 and "Traceback" not in info.output, info.output
    assert f"{checkpoints_of(run)[-1].name}: DAMAGED, does not verify: " in info.output
    assert f"continue from the newest that does with: csph restart {checkpoints_of(run)[-2]}" in info.output


def test_flipped_bytes_in_every_checkpoint_are_refused_saying_none_verifies(run_with_checkpoints, tmp_path):
    run = copy_run(run_with_checkpoints, tmp_path)
    for seed, path in enumerate(checkpoints_of(run)):
        _flip_bytes(path, seed, within_metadata=seed % 2 == 1)
    r = runner.invoke(app, ["restart", str(run), "--set", "time.end=0.004"])
    clean_failure(r, "does not verify", f"No other checkpoint in {run / 'checkpoints'} verifies",
                  f"csph run {run / 'case.yaml'} --output <a new folder>")
    info = runner.invoke(app, ["info", str(run)])
    assert info.exit_code == 0 and "Traceback" not in info.output, info.output
    assert info.output.count("DAMAGED, does not verify") == 3 and "no checkpoint verifies" in info.output


@pytest.fixture
def tmpfs(tmp_path):
    """tmpfs(size) mounts a small tmpfs, where the machine lets us (root in a container that allows it)."""
    mounted = []

    def mount(size: str) -> Path:
        where = tmp_path / f"mnt{len(mounted)}"
        where.mkdir()
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
                              capture_output=True)
        if done.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here: {done.stderr.decode().strip()}")
        mounted.append(where)
        return where

    try:
        yield mount
    finally:
        for where in mounted:
            subprocess.run(["umount", "-l", str(where)], capture_output=True)


def test_a_full_disk_stops_the_run_with_a_message_and_keeps_what_was_written(tmpfs, tmp_path):
    case = case_file(tmp_path, 0.05)  # 50 snapshots of about 40 kB: far more than 160 KiB
    out = tmpfs("160k") / "run"
    r = runner.invoke(app, ["run", str(case), "-o", str(out), "--no-progress", "--set", "guard.mach=2"])
    # the disk filled before the first checkpoint: nothing to restart from, so the way on is the same run again
    clean_failure(r, f"output: writing into {out} failed", "No space left on device",
                  "no checkpoint was written yet, so there is nothing to restart from",
                  f"start again with csph run {case} --set guard.mach=2 -o {out} --overwrite.")
    assert "csph restart" not in r.output
    snapshots = sorted((out / "snapshots").glob("snapshot_*.h5"))
    assert snapshots, "the first snapshots fit"
    for path in snapshots:
        read_snapshot(path)  # every file under its final name is whole
    assert not list(out.rglob("*.tmp"))


def test_a_full_disk_after_a_checkpoint_says_to_restart_from_it(tmpfs, tmp_path):
    case = case_file(tmp_path, 0.05, checkpoint_every=0.001)  # the checkpoint at 1 ms fits; at 2 ms the disk is full
    out = tmpfs("500k") / "run"
    r = runner.invoke(app, ["run", str(case), "-o", str(out), "--no-progress"])
    clean_failure(r, f"output: writing into {out} failed", "No space left on device",
                  "The snapshots and checkpoints written before are kept", f"then continue with csph restart {out}.")
    checkpoints = sorted((out / "checkpoints").glob("checkpoint_*.h5"))
    assert checkpoints
    read_checkpoint(checkpoints[-1])


def test_a_run_whose_only_checkpoint_is_unfinished_is_refused_saying_so(run_with_checkpoints, tmp_path):
    run = copy_run(run_with_checkpoints, tmp_path)
    checkpoints = sorted((run / "checkpoints").glob("checkpoint_*.h5"))
    checkpoints[-1].rename(checkpoints[-1].with_name(checkpoints[-1].name + ".tmp"))
    for path in checkpoints[:-1]:
        path.unlink()
    r = runner.invoke(app, ["restart", str(run)])
    clean_failure(r, f"restart: {run} has no checkpoint to continue from: {checkpoints[-1].name}.tmp is an "
                     f"unfinished checkpoint write (a process killed while writing; safe to delete)",
                  f"start the run again with csph run {run / 'case.yaml'} --output <a new folder>")
    info = runner.invoke(app, ["info", str(run)])
    assert "unfinished checkpoint write" in info.output


def test_a_read_only_run_folder_refuses_the_restart_and_keeps_its_files(tmpfs, tmp_path):
    case = case_file(tmp_path, 0.001)
    mount = tmpfs("2m")
    out = mount / "run"
    r = runner.invoke(app, ["run", str(case), "-o", str(out), "--no-progress"])
    assert r.exit_code == 0, r.output
    checkpoint = sorted((out / "checkpoints").glob("*.h5"))[-1]
    before = checkpoint.read_bytes()
    assert subprocess.run(["mount", "-o", "remount,ro", str(mount)]).returncode == 0
    clean_failure(runner.invoke(app, ["restart", str(out), "--set", "time.end=0.002"]), "cannot write into the run folder")
    clean_failure(runner.invoke(app, ["run", str(case), "-o", str(mount / "other"), "--no-progress"]),
                  "cannot create")
    assert checkpoint.read_bytes() == before
    read_checkpoint(checkpoint)


# ---------------------------------------------------------------------------------------------
# malformed YAML and junk values, generated


QUICKSTART = (ROOT / "cases" / "quickstart.yaml").read_text()


def _leaf_paths(data, prefix=""):
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _leaf_paths(v, f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(data, list):
        for k, v in enumerate(data):
            yield from _leaf_paths(v, f"{prefix}.{k}")
    else:
        yield prefix


def _resolved_leaves() -> list[str]:
    """Every field of the resolved quick-start case: defaults included, so every section of the schema
    that the case does not spell out (scheme.csph, guard, reference, ...) is reached too."""
    from csph.case.loader import load_case

    return sorted(_leaf_paths(load_case(ROOT / "cases" / "quickstart.yaml").case.model_dump(mode="json")))


LEAVES = _resolved_leaves()
junk = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6), st.text(max_size=8),
                 st.none(), st.booleans(), st.lists(st.floats(-1e3, 1e3), max_size=4),
                 st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(path=st.sampled_from(LEAVES), value=junk)
def test_junk_anywhere_in_a_case_is_exit_0_or_2_with_a_message(tmp_path, path, value):
    case = tmp_path / "case.yaml"
    case.write_text(QUICKSTART)
    r = runner.invoke(app, ["validate", str(case), "--set", f"{path}={yaml.safe_dump(value, default_flow_style=True).strip().removesuffix('...').strip()}"])
    assert r.exit_code in (0, 2), (path, value, r.output)
    assert r.exception is None or isinstance(r.exception, SystemExit), (path, value, r.exception)
    if r.exit_code == 2:
        assert "Traceback" not in r.output and r.output.strip()


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.integers(0, len(QUICKSTART)), insert=st.text(alphabet=":{}[]-#&*!|>'\"%@`\t ,\n", max_size=3))
def test_malformed_yaml_is_exit_0_or_2_with_a_message(tmp_path, cut, insert):
    """The case text cut anywhere, with YAML's special characters inserted there."""
    case = tmp_path / "case.yaml"
    case.write_text(QUICKSTART[:cut] + insert + QUICKSTART[cut:])
    r = runner.invoke(app, ["validate", str(case)])
    assert r.exit_code in (0, 2), (cut, insert, r.output)
    assert r.exception is None or isinstance(r.exception, SystemExit), (cut, insert, r.exception)
    if r.exit_code == 2:
        assert "Traceback" not in r.output and r.output.strip()


def test_a_case_too_large_for_the_memory_is_refused_before_building(tmp_path):
    """The quick-start box given in millimetres (800 m long at a 2 cm spacing): about 1e12 particles."""
    case = tmp_path / "case.yaml"
    case.write_text(QUICKSTART)
    r = runner.invoke(app, ["validate", str(case), "--set", "walls.0.max=[800, 200, 500]",
                            "--set", "fluid_blocks.0.max=[200, 200, 400]"])
    clean_failure(r, "particles.spacing: the case needs about", "GiB of memory", "in metres")
