"""Shared test settings.

Hypothesis draws its examples from a fixed sequence ("ci" profile, derandomized), so that the suite on a
clean clone passes or fails the same way every time. `pytest --hypothesis-profile=explore` draws fresh
random examples instead, for hunting new failures (then add what it finds as a fixed example).
"""

import os

# Each worker process of pytest-xdist (`-n auto` in pyproject.toml) gets its share of the cores for numba's
# parallel loops: two workers with two threads each on two cores would only contend. Set before numba loads.
_workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
if _workers > 1 and "NUMBA_NUM_THREADS" not in os.environ:
    os.environ["NUMBA_NUM_THREADS"] = str(max(1, (os.cpu_count() or 1) // _workers))

import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

settings.register_profile("ci", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile("ci")


@pytest.fixture(autouse=True, scope="session")
def _a_cache_folder_of_the_tests_own(tmp_path_factory):
    """`csph bench` records its figures in the user's cache folder ($XDG_CACHE_HOME/csph), which `csph validate`
    reads for its run-time estimate: the tests use a folder of their own, so that they neither leave a record
    behind nor depend on one (subprocesses inherit it)."""
    os.environ["XDG_CACHE_HOME"] = str(tmp_path_factory.mktemp("cache"))


def pytest_collection_modifyitems(config, items):
    """Tests that share a module-scoped fixture (one run read by several checks) go to one xdist worker
    together (`--dist loadgroup`), so that the run is made once; every other test is shared out freely."""
    for item in items:
        definitions = getattr(getattr(item, "_fixtureinfo", None), "name2fixturedefs", {})
        if any(chain and chain[-1].scope == "module" for chain in definitions.values()):
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))
