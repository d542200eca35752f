"""HDF5 files written atomically, with failures (a full disk, a read-only folder) as plain OSError.

A file is written under a temporary name, flushed, fsync'ed and renamed, so a reader never sees half a
file under the final name. h5py reports a failed write badly: a RuntimeError whose text holds the errno,
and more errors printed from deallocation, after the fact. Here a write is refused before it starts when
the disk has clearly too little space, the deallocation noise is silenced while a write is under way, and
whatever failed comes out as one OSError naming the file and the cause.
"""

from __future__ import annotations

import errno
import gc
import os
import re
import shutil
import sys
from contextlib import contextmanager
from pathlib import Path

import h5py

# HDF5 metadata and our attributes on top of the arrays' bytes
OVERHEAD_BYTES = 64 * 1024


def _errno_of(error: BaseException) -> int:
    if isinstance(error, OSError) and error.errno:
        return error.errno
    found = re.search(r"errno = (\d+)", str(error))
    return int(found.group(1)) if found else errno.EIO


def _check_free_space(folder: Path, expected_bytes: int) -> None:
    try:
        free = shutil.disk_usage(folder).free
    except OSError:
        return
    needed = int(1.05 * expected_bytes) + OVERHEAD_BYTES
    if free < needed:
        raise OSError(errno.ENOSPC, f"No space left on device: {needed} bytes needed, {free} free")


@contextmanager
def atomic_h5(path: Path, expected_bytes: int = 0, userblock_size: int = 0, seal=None):
    """`with atomic_h5(path, n) as f:` fill the h5py File f; it appears under `path` only when complete.
    `userblock_size`: bytes before the HDF5 data left to the application; `seal(tmp)` runs on the closed
    file before the rename (it writes the checksum header there)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    _check_free_space(path.parent, expected_bytes + userblock_size)
    hook = sys.unraisablehook
    sys.unraisablehook = lambda unraisable: None  # h5py's failed closes, reported at deallocation
    try:
        f = h5py.File(tmp, "w", userblock_size=userblock_size)
        try:
            yield f
            f.flush()
            os.fsync(f.id.get_vfd_handle())
        finally:
            f.close()
        if seal is not None:
            seal(tmp)
        os.replace(tmp, path)
    except (OSError, RuntimeError) as e:
        gc.collect()  # let h5py drop what it still holds of the failed file, while its noise is silenced
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        code = _errno_of(e)
        raise OSError(code, os.strerror(code), str(path)) from None
    finally:
        gc.collect()
        sys.unraisablehook = hook
