"""`csph info`: what a run folder (or one checkpoint) holds, and how to go on with it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from csph.errors import CsphError
from csph.io.checkpoint import CheckpointError, read_checkpoint

KIND_NAMES = ("fluid", "wall", "inlet reserve")


def _checkpoint_line(path: Path) -> tuple[str, dict | None]:
    """One line about a checkpoint (step, time, version, validity) and its contents when it verifies."""
    try:
        data = read_checkpoint(path, load=False)  # checksums verified block by block, nothing kept
    except CheckpointError as e:
        return f"{path.name}: {'DAMAGED, does not verify' if e.damaged else 'OTHER FORMAT'}: {e.problem}", None
    import h5py

    with h5py.File(path, "r") as f:
        kind = f["state/kind"][: int(data["n_owned"])]
    kinds = np.bincount(kind.astype(np.int64), minlength=3)
    counts = ", ".join(f"{int(c)} {KIND_NAMES[k]}" for k, c in enumerate(kinds) if c)
    writer = f" by {data['writer']}" if int(data.get("ranks", 1)) > 1 and "writer" in data else ""
    return (f"{path.name}: step {int(data['step'])}, t = {float(data['time']):.6g} s, {counts}; csph "
            f"{data['csph_version']}, format {data['format_version']}, written on {int(data.get('ranks', 1))} "
            f"rank(s){writer}; checksums valid"), data


def _run_status(log: Path) -> str | None:
    """The last thing run.log says about how the run ended, if it ended."""
    if not log.is_file():
        return None
    status = None
    for line in log.read_text(errors="replace").splitlines():
        if line.startswith("|"):
            continue  # a traceback under an internal error's line
        text = line.split(" ", 3)[-1] if line.count(" ") >= 3 else line
        if "finished:" in text:
            status = "finished: " + text.split("finished:", 1)[1].strip()
        elif text.startswith("stopped by"):
            status = text
        elif text.startswith("run stopped:"):
            status = "failed: " + text[len("run stopped:"):].strip()
        elif "restart of case" in text or text.startswith("csph "):
            status = None  # a new start: whatever ended the earlier part is history
    return status


def _jet_lines(diag: dict, case) -> list[str]:
    """Per inlet, the jet's landing and its contact point's excursion from then on (diagnostics.csv's
    inlet{k}_* columns; csph.analysis.fill), in mm and in inlet widths: a buckling or coiling measure."""
    from csph.analysis.fill import contact_after_landing, excursion_amplitude
    from csph.case.derived import inlet_widths

    lines = []
    for k, inlet in enumerate(case.inlets):
        length, excursion = diag.get(f"inlet{k}_jet_length"), diag.get(f"inlet{k}_excursion")
        if length is None or excursion is None:
            continue
        landing = contact_after_landing(length, excursion, diag["time"])
        if landing is None:
            continue
        width = inlet_widths(inlet)[0]
        landed_at, after = landing
        if len(after) < 2:
            lines.append(f"  inlet {k}: the front reached {length.max():.4g} m from the exit; too few outputs since "
                         f"to measure the contact point")
            continue
        median, amplitude, largest = np.median(after), excursion_amplitude(after), after.max()
        lines.append(f"  inlet {k}: the front reached {length.max():.4g} m from the exit at t = {landed_at:.4g} s; "
                     f"from then on ({len(after)} outputs) the contact point lay off the axis by a median "
                     f"{median * 1e3:.3g} mm ({median / width:.2f} widths), an amplitude (90th percentile) of "
                     f"{amplitude * 1e3:.3g} mm ({amplitude / width:.2f}) and at most {largest * 1e3:.3g} mm "
                     f"({largest / width:.2f})")
    return lines


def run_report(path: Path, tail: int = 5) -> str:
    """The report `csph info` prints."""
    from csph.case.loader import load_case
    from csph.errors import CaseError
    from csph.io.diagnostics import read_diagnostics

    path = Path(path)
    if path.is_file():
        line, data = _checkpoint_line(path)
        if data is None and not path.suffix == ".h5":
            raise CsphError(f"info: {path} is neither a run folder nor a checkpoint")
        return f"checkpoint {path}\n  {line}"
    if not (path / "case.yaml").is_file():
        raise CsphError(f"info: {path} is not a csph run folder (no case.yaml); give the folder `csph run` wrote")
    lines = [f"run folder {path}"]
    try:
        case = load_case(path / "case.yaml").case
        model = case.fluid.model
        lines.append(f"  case {case.name}: {case.dimension}D, spacing {case.particles.spacing:g} m, {model} fluid, "
                     f"end time {case.time.end:g} s" + (f" ({case.description})" if case.description else ""))
        end = case.time.end
    except CaseError as e:
        case = None
        lines.append(f"  case.yaml does not load: {e.messages[0]}")
        end = None
    status = _run_status(path / "run.log")
    diag_file = path / "diagnostics.csv"
    diag = read_diagnostics(diag_file) if diag_file.is_file() else None
    if diag is not None and len(diag["step"]):
        t, step, wall = diag["time"][-1], int(diag["step"][-1]), diag["wall_seconds"][-1]
        share = f" of {end:g} s ({100 * t / end:.1f} %)" if end else ""
        lines.append(f"  progress: step {step}, t = {t:.6g} s{share}, {wall:.1f} s of wall clock, "
                     f"{int(diag['n_fluid'][-1])} fluid particles")
    lines.append(f"  status: {status or 'no end recorded in run.log: still running, or killed without a checkpoint'}")
    snapshots = sorted((path / "snapshots").glob("snapshot_*.h5"))
    lines.append(f"  snapshots: {len(snapshots)}" + (f", latest {snapshots[-1].name}" if snapshots else ""))
    crashes = sorted(path.glob("crash_step_*.h5"))
    if crashes:
        lines.append(f"  crash snapshot: {crashes[-1].name} (the state the blow-up guard stopped; "
                     f"csph export-vtk {crashes[-1]} to see it)")
    checkpoints = sorted((path / "checkpoints").glob("checkpoint_*.h5"))
    lines.append(f"  checkpoints: {len(checkpoints) or 'none'}")
    last_valid = None
    last_data = None
    for cp in checkpoints:
        line, data = _checkpoint_line(cp)
        lines.append(f"    {line}")
        if data is not None:
            last_valid, last_data = cp, data
    leftovers = sorted((path / "checkpoints").glob("*.tmp"))
    if leftovers:
        lines.append(f"    {len(leftovers)} unfinished checkpoint write(s) ({leftovers[0].name}...): a process "
                     f"killed while writing; safe to delete")
    if diag is not None and len(diag["step"]):
        lines.append(f"  diagnostics (last {min(tail, len(diag['step']))} rows of {len(diag['step'])}):")
        columns = ("step", "time", "dt", "n_fluid", "max_speed", "max_density_error", "kinetic_energy")
        lines.append("    " + " ".join(f"{c:>17}" for c in columns))
        for k in range(max(0, len(diag["step"]) - tail), len(diag["step"])):
            lines.append("    " + " ".join(f"{int(diag[c][k]):>17d}" if c in ("step", "n_fluid")
                                           else f"{diag[c][k]:>17.6g}" for c in columns))
    if diag is not None and len(diag["step"]) and case is not None:
        lines += _jet_lines(diag, case)
    if last_valid is None:
        lines.append(f"  resume: no checkpoint verifies; start again with: csph run {path / 'case.yaml'} "
                     f"--output <a new folder>")
    elif checkpoints and last_valid != checkpoints[-1]:
        lines.append(f"  resume: the latest checkpoint does not verify; continue from the newest that does with: "
                     f"csph restart {last_valid}")
    elif end is not None and float(last_data["time"]) >= end * (1 - 1e-12):
        lines.append(f"  resume: the run reached its end time; go further with: csph restart {path} "
                     f"--set time.end=<later time>")
    else:
        lines.append(f"  resume: csph restart {path}")
    return "\n".join(lines)
