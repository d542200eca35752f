"""csph: corrected SPH for viscoelastic free-surface flows."""

import hashlib
import os
import shutil
from pathlib import Path

__version__ = "0.1.0"


def _numba_cache_folder() -> None:
    """Point numba's cache at a folder named by a digest of every csph source file (unless NUMBA_CACHE_DIR
    is set already).

    numba checks a cached kernel only against the file its own function is in. A kernel compiled from
    functions in other files (the loops inline the models, the kernel and the wall values) would otherwise
    keep their old code after those files change. With the folder keyed by all sources, any change starts
    from an empty cache. Folders of other digests are removed, so that only the current one takes space.
    numba reads the variable when it compiles, so setting it here works even after numba is imported."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    package = Path(__file__).resolve().parent
    digest = hashlib.sha1()
    for source in sorted(package.rglob("*.py")):
        digest.update(source.relative_to(package).as_posix().encode())
        digest.update(source.read_bytes())
    name = f"numba-{digest.hexdigest()[:16]}"
    home = package / "__pycache__"
    if not os.access(package, os.W_OK):  # an installed, read-only copy: the user's cache folder
        home = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "csph" / "kernels"
    for stale in home.glob("numba-*"):
        if stale.name != name:
            shutil.rmtree(stale, ignore_errors=True)
    os.environ["NUMBA_CACHE_DIR"] = str(home / name)


_numba_cache_folder()
