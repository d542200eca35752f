"""Every repository file that the documentation, the studies, the benchmarks, the cases and the code point
to exists."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# a repository path: a top-level folder of the repository, then a file name with an extension
FOLDERS = "benchmarks|cases|csph|docs|scripts|studies|tests"
PATH = re.compile(rf"(?<![\w./-])((?:{FOLDERS})/[\w./-]*\w\.(?:py|md|yaml|json|stl))")
NOT_IN_THE_REPOSITORY = {
    "cases/fill.yaml",  # a user's own case, in docs/restart.md's batch script
    "benchmarks/results/precision_bench.json",  # what benchmarks/precision_bench.py writes when run
}


def _sources() -> list[Path]:
    files = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "studies").glob("*")),
             *sorted((ROOT / "benchmarks").glob("*")), *sorted((ROOT / "cases").glob("*.yaml")),
             *sorted((ROOT / "csph").rglob("*.py"))]
    return [f for f in files if f.is_file() and f.suffix in (".md", ".py", ".yaml")]


def test_every_repository_path_mentioned_exists():
    missing = []
    for source in _sources():
        for line_no, line in enumerate(source.read_text(encoding="utf-8").splitlines(), 1):
            for path in PATH.findall(line):
                if path not in NOT_IN_THE_REPOSITORY and not (ROOT / path).exists():
                    missing.append(f"{source.relative_to(ROOT)}:{line_no}: {path}")
    assert not missing, "\n".join(missing)
