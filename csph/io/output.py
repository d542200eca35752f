"""The folders csph writes: created only once the case is known to be good, never overwritten by surprise.

Every folder a command creates gets a marker file, `csph-folder.json`, naming the command and the csph
version. `--overwrite` replaces a folder only when it is csph's: it holds the marker (or, written before
markers, is laid out exactly as csph lays out that kind of folder), and every file in it is one that kind
of folder holds. Anything else is refused with a message, and nothing is deleted.
"""

from __future__ import annotations

import fnmatch
import json
import os
import re
from datetime import datetime, timezone
from pathlib import Path

from csph import __version__
from csph.errors import OutputError

MARKER = "csph-folder.json"

# what each command writes into its folder, as patterns of paths relative to the folder (`*` spans
# sub-folders too); the marker belongs to every kind
_PREVIEW_FILES = ("preview*.png", "preview.vtu")
_EXPORT_FILES = ("*.pvd", "*.vtp", "*.vtu", "*.vtkhdf", "*.tmp")
LAYOUTS: dict[str, tuple[str, ...]] = {
    "run": ("case.yaml", "run.log", "diagnostics.csv", "crash_step_*.h5", "*.h5.tmp",
            "snapshots/snapshot_*.h5", "snapshots/*.tmp", "checkpoints/checkpoint_*.h5", "checkpoints/*.tmp",
            "plots/*.png", *(f"vtk/*/{p}" for p in (MARKER, *_EXPORT_FILES)),
            *(f"preview/{p}" for p in (MARKER, *_PREVIEW_FILES))),
    "rheometry": ("case.yaml", "steady_*.csv", "startup_*.csv", "steady.png", "startup.png"),
    "study": ("study.csv", "study.md", "study.png", "variants/*/result.json"),
    "preview": _PREVIEW_FILES,
    "export": _EXPORT_FILES,
}
COMMANDS = {"run": "csph run", "rheometry": "csph rheometry", "study": "csph study", "preview": "csph preview",
            "export": "csph export-vtk"}
# the first line of a run.log: "2025-01-31 12:00:00,000 INFO csph 0.1.0, case NAME from ..." (or
# "csph 0.1.0: restart of case ...")
_RUN_LOG_START = re.compile(r"^\S+ \S+ INFO csph [^\s,:]+[,:] ")


def write_marker(folder: Path, kind: str) -> Path:
    """Mark `folder` as written by the command of `kind` (a key of LAYOUTS)."""
    path = Path(folder) / MARKER
    path.write_text(json.dumps({
        "written_by": COMMANDS[kind],
        "kind": kind,
        "csph_version": __version__,
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "about": f"csph wrote this folder; csph may replace it (--overwrite) only while this file is here "
                 f"and the folder holds nothing but what {COMMANDS[kind]} writes",
    }, indent=1) + "\n")
    return path


def read_marker(folder: Path) -> dict | None:
    """The marker's content, or None when the folder has none (or one that is not csph's JSON)."""
    try:
        data = json.loads((Path(folder) / MARKER).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("kind") not in LAYOUTS:
        return None
    return data


def _files(folder: Path) -> list[str]:
    """Every file (and link) below `folder`, as paths relative to it; links are not followed."""
    found = []
    for root, dirs, files in os.walk(folder):
        rel = Path(root).relative_to(folder)
        for name in files + [d for d in dirs if (Path(root) / d).is_symlink()]:
            found.append((rel / name).as_posix())
    return sorted(found)


def _matches(rel: str, kind: str) -> bool:
    return rel == MARKER or any(fnmatch.fnmatchcase(rel, p) for p in LAYOUTS[kind])


# a folder csph wrote before it marked its folders: laid out as csph lays out that kind, with at least
# one file matching each group of patterns
_LEGACY_REQUIRED: dict[str, tuple[tuple[str, ...], ...]] = {
    "run": (("case.yaml",), ("run.log",)),
    "rheometry": (("case.yaml",), ("steady_*.csv",)),
    "study": (("study.csv", "variants/*/result.json"),),
    "preview": (("preview.vtu",),),
    "export": (("*.pvd", "*.vtkhdf"),),
}


def _legacy_kind(folder: Path, files: list[str]) -> str | None:
    """The kind of an unmarked folder whose files are all ones csph writes in that kind, laid out as
    csph lays it out (a run folder's run.log must begin as csph begins it); else None."""
    for kind, required in _LEGACY_REQUIRED.items():
        if not all(any(fnmatch.fnmatchcase(f, p) for f in files for p in group) for group in required):
            continue
        if not all(_matches(f, kind) for f in files):
            continue
        if kind == "run":
            try:
                with open(folder / "run.log", errors="replace") as f:
                    if not _RUN_LOG_START.match(f.readline()):
                        continue
            except OSError:
                continue
        return kind
    return None


def _listing(items: list[str], limit: int = 5) -> str:
    shown = ", ".join(items[:limit])
    return shown + (f" and {len(items) - limit} more" if len(items) > limit else "")


def _top_entries(folder: Path) -> list[str]:
    return sorted(p.name + ("/" if p.is_dir() and not p.is_symlink() else "") for p in folder.iterdir())


def _only_a_preview(folder: Path) -> bool:
    """Whether the folder holds nothing but the preview/ folder csph preview wrote (a run writes beside it)."""
    entries = list(folder.iterdir())
    return (len(entries) == 1 and entries[0].name == "preview" and entries[0].is_dir()
            and not entries[0].is_symlink() and _csph_kind(entries[0]) == "preview")


def _csph_kind(folder: Path) -> str | None:
    """The kind of csph folder this is, with nothing in it that that kind does not hold; else None."""
    files = _files(folder)
    marker = read_marker(folder)
    if marker is not None:
        return marker["kind"] if all(_matches(f, marker["kind"]) for f in files) else None
    return _legacy_kind(folder, files)


def _inside(path: Path, folder: Path) -> bool:
    try:
        Path(path).resolve().relative_to(Path(folder).resolve())
        return True
    except (OSError, ValueError):
        return False


def check_output_dir(path: Path, overwrite: bool, kind: str = "run", keep: tuple[Path, ...] = ()) -> None:
    """Raise OutputError if `path` cannot be used as the folder of a `kind` command; touches nothing.

    `keep`: files that must survive (the case file being run): a folder holding one is never emptied."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"output: {path} exists and is not a folder; choose another with --output DIR.")
    if not path.is_dir() or not any(path.iterdir()):
        return
    if kind == "run" and _only_a_preview(path):
        return  # the case's preview: the run writes beside it and keeps it
    if not overwrite:
        raise OutputError(
            f"output: the folder {path} is not empty; its earlier results are kept. "
            "Pass --overwrite to replace them (only a folder csph wrote is replaced), or choose another "
            "folder with --output DIR."
        )
    for kept in keep:
        if kept is not None and Path(kept).exists() and _inside(kept, path):
            raise OutputError(
                f"output: the case file {kept} lies inside {path}, which --overwrite would empty, so nothing "
                f"was deleted. Copy the case file out of the folder and run the copy, or choose another "
                f"folder with --output DIR.")
    files = _files(path)
    marker = read_marker(path)
    if marker is not None:
        foreign = [f for f in files if not _matches(f, marker["kind"])]
        if foreign:
            raise OutputError(
                f"output: {path} was written by {COMMANDS[marker['kind']]} but also holds files it does not "
                f"write ({_listing(foreign)}); --overwrite replaces only what csph wrote, so nothing was "
                f"deleted. Move those files out of the folder, or choose another folder with --output DIR.")
        return
    if _legacy_kind(path, files) is None:
        entries = _top_entries(path)
        raise OutputError(
            f"output: {path} is not a folder csph wrote (it has no {MARKER}) and it holds {len(entries)} "
            f"entries ({_listing(entries)}); --overwrite replaces only folders csph wrote, so nothing was "
            f"deleted. Choose another folder with --output DIR (csph creates it), or empty this one yourself.")


def _empty(path: Path, keep_preview: bool) -> None:
    """Delete the files of a folder that check_output_dir or claim_folder found csph wrote (with
    `keep_preview`, all but its preview/ folder), then the sub-folders that held only those files."""
    emptied: set[Path] = set()
    for rel in _files(path):
        if keep_preview and rel.startswith("preview/"):
            continue
        (path / rel).unlink()
        emptied.update(p for p in (path / rel).parents if p != path and path in p.parents)
    for folder in sorted(emptied, key=lambda p: -len(p.parts)):
        if not any(folder.iterdir()):
            folder.rmdir()


def prepare_output_dir(path: Path, overwrite: bool, subfolders: tuple[str, ...] = ("snapshots",),
                       kind: str = "run", keep: tuple[Path, ...] = ()) -> Path:
    """Create `path` (its subfolders and its marker), refusing what check_output_dir refuses; with
    `overwrite`, a folder csph wrote is emptied first (a run keeps the case's preview/ folder)."""
    path = Path(path)
    check_output_dir(path, overwrite, kind, keep)
    try:
        if path.is_dir() and any(path.iterdir()):
            _empty(path, keep_preview=kind == "run")
        path.mkdir(parents=True, exist_ok=True)
        for sub in subfolders:
            (path / sub).mkdir(exist_ok=True)
        write_marker(path, kind)
    except OSError as e:
        raise OutputError(f"output: cannot create {path}: {e.strerror}; choose another folder with --output DIR.")
    return path


def claim_folder(path: Path, kind: str, what: str, empty: bool = False) -> Path:
    """Let a command that writes into a folder of its own (csph study, csph preview, csph export-vtk's
    format folder) use `path`: create it with its marker, or check that it is empty or one this kind of
    command wrote, and refuse any other folder, whose files it could overwrite. `empty`: delete what the
    command wrote there before (it rewrites the folder whole). `what` starts the messages."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{what}: {path} exists and is not a folder; choose another with --output DIR.")
    if path.is_dir() and any(path.iterdir()):
        found = _csph_kind(path)
        if found != kind:
            entries = _top_entries(path)
            why = (f"it was written by {COMMANDS[found]}" if found is not None
                   else f"it is not a folder {COMMANDS[kind]} wrote (no {MARKER}, or files it does not write)")
            raise OutputError(
                f"{what}: {path} holds {len(entries)} entries ({_listing(entries)}) and {why}; "
                f"{COMMANDS[kind]} writes only into an empty folder or one it wrote itself, so that it never "
                f"overwrites other files, and nothing was changed. Choose another folder with --output DIR "
                f"(csph creates it).")
    try:
        if empty and path.is_dir():
            _empty(path, keep_preview=False)
        path.mkdir(parents=True, exist_ok=True)
        if read_marker(path) is None:
            write_marker(path, kind)
    except OSError as e:
        raise OutputError(f"{what}: cannot create {path}: {e.strerror}; choose another folder with --output DIR.")
    return path
