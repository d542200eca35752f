"""Shared test settings.

Hypothesis draws its examples from a fixed sequence ("ci" profile, derandomized), so that the suite on a
clean clone passes or fails the same way every time. `pytest --hypothesis-profile=explore` draws fresh
random examples instead, for hunting new failures (then add what it finds as a fixed example).
"""

import os

import pytest
from hypothesis import settings

settings.register_profile("ci", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile("ci")


@pytest.fixture(autouse=True, scope="session")
def _a_cache_folder_of_the_tests_own(tmp_path_factory):
    """`csph bench` records its figures in the user's cache folder ($XDG_CACHE_HOME/csph), which `csph validate`
    reads for its run-time estimate: the tests use a folder of their own, so that they neither leave a record
    behind nor depend on one (subprocesses inherit it)."""
    os.environ["XDG_CACHE_HOME"] = str(tmp_path_factory.mktemp("cache"))
