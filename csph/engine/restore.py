"""Restarts: which checkpoint a restart continues from, what it may change, what of the run folder it
keeps, and a Simulation in the state of a checkpoint that csph.io.checkpoint has read."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from csph import __version__
from csph.engine.simulation import Simulation
from csph.errors import CaseError, CsphError, OutputError
from csph.io.checkpoint import (checkpoint_positions, read_checkpoint, read_neighbour_reference, read_share,
                                simulation_state)

__all__ = ["ALLOWED_ON_RESTART", "latest_checkpoint", "read_restart", "refused_changes", "restart_notes",
           "restore_simulation", "truncate_after", "write_restart_case"]


# what a restart may change: when the run ends, what it writes, the guard's thresholds, the step's
# safety factors, integrator and viscous treatment (so that a run the guard stopped can go on from its last
# checkpoint with a smaller step, or a run can change to the integrator or the implicit viscosity its binding
# limit favours),
# and an inlet's perturbation (it acts only on the layers released from then on, so a jet that stayed
# symmetric can be seeded later). Each entry covers the fields below it; N stands for any list index.
ALLOWED_ON_RESTART = ("time.end", "time.max_steps", "time.step", "time.integrator", "time.acoustic_factor",
                      "time.viscous_factor", "time.viscosity", "time.viscous_tolerance", "time.viscous_max_iterations",
                      "time.force_factor", "output.every", "output.diagnostics_every", "output.checkpoint_every",
                      "output.checkpoint_wall_every", "output.checkpoints_kept", "guard.", "inlets.N.perturbation")


def _allowed_on_restart(path: str) -> bool:
    """Whether a restart may change this dotted path (an entry of ALLOWED_ON_RESTART or a field below one)."""
    parts = path.split(".")
    for entry in ALLOWED_ON_RESTART:
        wanted = entry.rstrip(".").split(".")
        below = entry.endswith(".")  # "guard.": the section's fields, not the section itself
        if len(parts) >= len(wanted) + below and all(
                w == p or (w == "N" and p.isdigit()) for w, p in zip(wanted, parts)):
            return True
    return False


def latest_checkpoint(run_or_checkpoint: Path) -> Path:
    """The checkpoint a restart continues from: the file given, or the latest in RUN/checkpoints.
    Either way it must sit in the checkpoints folder of a run folder, which the restart writes into."""
    path = Path(run_or_checkpoint)
    if path.is_file():
        run = path.parent.parent
        if path.parent.name != "checkpoints" or not (run / "case.yaml").is_file():
            raise OutputError(f"restart: {path} is not in the checkpoints folder of a run folder (no "
                              f"{run / 'case.yaml'}); the restart writes into the run folder the checkpoint "
                              f"belongs to, so give RUN/checkpoints/checkpoint_*.h5 or the run folder")
        return path
    if not path.exists():
        raise OutputError(f"restart: {path} does not exist; give a run folder or a checkpoint file")
    found = sorted((path / "checkpoints").glob("checkpoint_*.h5")) if path.is_dir() else []
    unfinished = sorted((path / "checkpoints").glob("checkpoint_*.h5.tmp")) if path.is_dir() else []
    if not found and unfinished and (path / "case.yaml").is_file():
        raise OutputError(f"restart: {path} has no checkpoint to continue from: {unfinished[-1].name} is an "
                          f"unfinished checkpoint write (a process killed while writing; safe to delete); start the "
                          f"run again with csph run {path / 'case.yaml'} --output <a new folder> (that case.yaml is "
                          f"the case as it ran, overrides applied)")
    if not found or not (path / "case.yaml").is_file():
        raise OutputError(f"restart: {path} is not a run folder with checkpoints (no case.yaml or no "
                          f"checkpoints/checkpoint_*.h5); give a run folder that `csph run` wrote with "
                          f"checkpoints, or a checkpoint file")
    return found[-1]


def _verify_restart_checkpoint(checkpoint: Path) -> None:
    """Verify a checkpoint to restart from (and read its attributes). One that does not verify is refused
    with the newest checkpoint of the same run that does."""
    from csph.io.checkpoint import CheckpointError, newest_verified

    try:
        read_checkpoint(checkpoint, load=False)
    except CheckpointError as e:
        if not e.damaged:
            raise CsphError(f"restart: {e.message}") from None
        valid = newest_verified(checkpoint.parent, skip=checkpoint)
        hint = (f"The newest checkpoint of this run that verifies is {valid}; continue from it with: "
                f"csph restart {valid}" if valid else
                f"No other checkpoint in {checkpoint.parent} verifies; start the run again with: "
                f"csph run {checkpoint.parent.parent / 'case.yaml'} --output <a new folder>")
        raise CsphError(f"restart: {e.message}. The file was damaged or changed after csph wrote it, so the "
                        f"run cannot continue from it. {hint}") from None


def read_restart(run_or_checkpoint: Path, overrides, comm):
    """What a restart continues: (checkpoint, run folder, the checkpoint's attributes, the case with
    `overrides`), after refusing a change the restart may not make and an end time the checkpoint has
    reached. Rank 0 verifies the checksums block by block; every rank then reads the
    attributes, and its own rows later in restore_simulation, so no rank holds the whole checkpoint."""
    from csph.case.loader import load_case_text

    checkpoint = latest_checkpoint(run_or_checkpoint)
    out = checkpoint.parent.parent
    comm.on_root(lambda: _verify_restart_checkpoint(checkpoint))
    data = read_checkpoint(checkpoint, load=False, verify=False)
    original = load_case_text(data["case_yaml"], out / "case.yaml", ()).case
    loaded = load_case_text(data["case_yaml"], out / "case.yaml", tuple(overrides))
    refused = refused_changes(original, loaded.case)
    if refused:
        raise CaseError([f"--set {path}: a restart may change only {', '.join(ALLOWED_ON_RESTART)}; this changes "
                         f"{path} from {old!r} to {new!r}. Start a new run for another case." for path, old, new in refused])
    if loaded.case.time.end <= float(data["time"]):
        raise CaseError([f"time.end: the checkpoint is at t = {float(data['time']):.6g} s, at or past the end time "
                         f"{loaded.case.time.end:.6g} s; give a later end with --set time.end=..."])
    return checkpoint, out, data, loaded


def refused_changes(original, case) -> list[tuple[str, object, object]]:
    """(dotted path, value in `original`, value in `case`) of each difference between two cases that a restart
    may not make (ALLOWED_ON_RESTART)."""
    differences = _case_differences(original.model_dump(mode="json"), case.model_dump(mode="json"))
    return [d for d in differences if not _allowed_on_restart(d[0])]


def restart_notes(data: dict, comm) -> list[str]:
    """What the log says of a continued run that need not be the same bits as one without a stop: another
    csph version (also printed, as a warning), another rank count."""
    notes = []
    if data.get("csph_version") != __version__:
        notes.append(f"the checkpoint was written by csph {data.get('csph_version')}, this is csph {__version__}: "
                     f"the continued run need not match, bit for bit, one run without a stop")
        if comm.rank == 0:
            print(f"warning: {notes[-1]}", file=sys.stderr)
    written_on = int(data.get("ranks", 1))
    if written_on != comm.size:
        notes.append(f"the checkpoint was written on {written_on} rank(s) and continues on {comm.size}: the same "
                     f"physics, not the same bits as a run without a stop")
    return notes


def write_restart_case(out: Path, loaded) -> None:
    """The case as the continued run runs it, into the run folder."""
    try:
        (out / "case.yaml").write_text(loaded.resolved_yaml())
    except OSError as e:
        raise OutputError(f"restart: cannot write into the run folder {out} ({e.strerror}); it must be "
                          f"writable (and have free space) for the continued run") from None


def _case_differences(a, b, prefix=""):
    """(dotted path, value in a, value in b) where two case dumps differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            out += _case_differences(a.get(k), b.get(k), f"{prefix}.{k}" if prefix else str(k))
        return out
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        out = []
        for k, (x, y) in enumerate(zip(a, b)):
            out += _case_differences(x, y, f"{prefix}.{k}")
        return out
    return [] if a == b else [(prefix, a, b)]


def truncate_after(out: Path, step: int, snapshot_index: int) -> None:
    """Drop what an interrupted run wrote after its checkpoint: diagnostics rows of later steps and
    snapshots from `snapshot_index` on."""
    diag = out / "diagnostics.csv"
    if diag.is_file():
        lines = diag.read_text().splitlines(keepends=True)
        kept = lines[:1] + [line for line in lines[1:] if int(line.split(",", 1)[0]) <= step]
        diag.write_text("".join(kept))
    for path in sorted((out / "snapshots").glob("snapshot_*.h5")):
        if int(path.stem.split("_")[1]) >= snapshot_index:
            path.unlink()


def restore_simulation(data: dict, case, comm=None):
    """A Simulation of `case` in the state of a checkpoint read by read_checkpoint (its attributes; the rows
    are read here from data["path"]). Each rank keeps the particles in its box of a decomposition of the
    checkpoint's particles, whatever the number of ranks that wrote it; one process keeps them all."""
    sim = Simulation(case, comm=comm)
    comm = sim.system.comm
    path = data["path"]
    sc = sim.scene
    # (MPI) the boxes are cut on rank 0 from the checkpoint's particles; each rank reads its own rows only
    comm.cut_boxes(lambda: checkpoint_positions(path), sc.lower, sc.upper, sc.periodic)
    share = read_share(path, lambda position, kind: comm.mine(position))
    sim.state.load_state(share)
    fresh_rates = sim.load_state(simulation_state(data))
    if sim.inflow is not None and sim.inflow.next_id is None:
        # the run had added no layer yet: the next id is the same on every rank
        largest = int(share["id"].max()) if len(share["id"]) else -1
        sim.inflow.next_id = int(comm.max(largest)) + 1
    nl = sim.system.neighbours
    # one process keeps the file's rows in their order: its list is rebuilt as it was built, from those
    # positions, which reproduces it exactly; shares read anew (MPI) build the list and the halo afresh
    reference = read_neighbour_reference(path) if comm.whole_state else None
    if reference is not None and reference.shape == sim.state.position.shape:
        nl.build(reference, sim.state.kind, sim.state.n_owned)
    nl.reference_position = None if reference is None else np.array(reference)
    if fresh_rates:
        # the rates in the file are not the present state's (Simulation.load_state)
        sim.system.evaluate()
        sim.integrator._measure()
    return sim
