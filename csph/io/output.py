"""The run folder: created only once the case is known to be good, never overwritten by surprise."""

from __future__ import annotations

import shutil
from pathlib import Path

from csph.errors import OutputError


def check_output_dir(path: Path, overwrite: bool) -> None:
    """Raise OutputError if `path` cannot be used as the run folder; touches nothing."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"output: {path} exists and is not a folder; choose another with --output DIR.")
    if path.is_dir() and any(path.iterdir()) and not overwrite:
        raise OutputError(
            f"output: the folder {path} is not empty; its earlier results are kept. "
            "Pass --overwrite to replace them, or choose another folder with --output DIR."
        )


def prepare_output_dir(path: Path, overwrite: bool, subfolders: tuple[str, ...] = ("snapshots",)) -> Path:
    """Create `path` (and its subfolders), refusing a non-empty folder unless `overwrite`, which empties it."""
    path = Path(path)
    check_output_dir(path, overwrite)
    if path.is_dir() and any(path.iterdir()):
        for child in path.iterdir():
            if child.is_dir() and not child.is_symlink():
                shutil.rmtree(child)
            else:
                child.unlink()
    try:
        path.mkdir(parents=True, exist_ok=True)
        for sub in subfolders:
            (path / sub).mkdir(exist_ok=True)
    except OSError as e:
        raise OutputError(f"output: cannot create {path}: {e.strerror}; choose another folder with --output DIR.")
    return path
