"""A pytest plugin for tests/test_doc_commands_run.py: the documented pytest command lines, each parsed by pytest's
own parser and applied to the tests as pytest applies it, after one collection of every test.

    CSPH_DOC_SELECTIONS='[["-k", "hydrostatic"], ...]' CSPH_DOC_SELECTIONS_OUT=out.json \
        python -m pytest --collect-only -q -n 0 -m "" -p tests.doc_selections_plugin tests

Each command line gets the ini file's addopts in front of it, as it would on the command line (so `pytest -k x`
leaves out the slow tests, `pytest -m slow -k x` takes only them); its paths (file, folder, file::name), its -k and
its -m expressions select from the collected tests with pytest's own matchers. out.json gets one entry per
command line: the number of tests it selects and the first of them, or the error pytest would stop with.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from _pytest.mark import deselect_by_keyword, deselect_by_mark


def _in_paths(nodeid: str, paths: list[str], root: Path) -> bool:
    for p in paths:
        p = p.rstrip("/")
        if p in ("", "."):
            return True
        file = Path(p.split("::")[0])
        if file.is_absolute():
            p = str(file.relative_to(root)) + p[len(str(file)):]
        if nodeid == p or nodeid.startswith((p + "::", p + "[", p + "/")):
            return True
    return False


def _select(session: pytest.Session, args: list[str]) -> dict:
    config = session.config
    root = Path(str(config.rootpath))
    try:
        ns = config._parser.parse([*config.getini("addopts"), *args])
    except (pytest.UsageError, SystemExit) as e:
        return {"error": f"pytest does not take these arguments: {e}"}
    paths = [str(p) for p in ns.file_or_dir or []]
    for p in paths:
        if not (root / p.split("::")[0]).exists():
            return {"error": f"file or folder not found: {p}"}
    chosen = [i for i in session.items if not paths or _in_paths(i.nodeid, paths, root)]
    if paths and not chosen:
        return {"error": f"no test in {' '.join(paths)}"}
    saved = config.option.keyword, config.option.markexpr
    config.option.keyword, config.option.markexpr = ns.keyword or "", ns.markexpr or ""
    try:
        deselect_by_keyword(chosen, config)
        deselect_by_mark(chosen, config)
    except pytest.UsageError as e:
        return {"error": str(e)}
    finally:
        config.option.keyword, config.option.markexpr = saved
    return {"selected": len(chosen), "first": [i.nodeid for i in chosen[:3]], "keyword": ns.keyword,
            "markexpr": ns.markexpr}


def pytest_collection_finish(session: pytest.Session) -> None:
    selections = os.environ.get("CSPH_DOC_SELECTIONS")
    if selections is None:
        return
    results = [_select(session, args) for args in json.loads(selections)]
    Path(os.environ["CSPH_DOC_SELECTIONS_OUT"]).write_text(json.dumps(results, indent=1))
