"""The tutorial's case (docs/tutorial.md, the yaml block after its `<!-- tutorial case: mould.yaml -->` line) is a
valid case, as `csph validate` finds it, with the fields and overrides the page's commands use."""

from __future__ import annotations

import re
from pathlib import Path

import yaml

from csph.case.checks import check_case
from csph.case.loader import load_case

TUTORIAL = Path(__file__).resolve().parents[1] / "docs" / "tutorial.md"
MARKER = "<!-- tutorial case: mould.yaml"


def test_the_tutorial_case_is_valid_and_takes_its_refinement(tmp_path):
    text = TUTORIAL.read_text(encoding="utf-8")
    found = re.search(re.escape(MARKER) + r".*?-->\s*\n```yaml\n(.*?)\n```", text, re.S)
    assert found, f"{TUTORIAL}: no yaml block after {MARKER!r}"
    case_file = tmp_path / "mould.yaml"
    case_file.write_text(found.group(1), encoding="utf-8")
    assert isinstance(yaml.safe_load(found.group(1)), dict)
    # the refinements the page runs its own case at (not those of the shipped cases it points to)
    spacings = set(re.findall(r"(?<![\w/])mould\.yaml[^`\n]*?--set particles\.spacing=([0-9.eE+-]+)", text))
    assert spacings, "the tutorial refines its case with --set particles.spacing"
    for overrides in [[], *([f"particles.spacing={s}"] for s in sorted(spacings))]:
        loaded = load_case(case_file, overrides)
        errors, _ = check_case(loaded)
        assert errors == [], (overrides, errors)
        assert loaded.case.inlets, "the tutorial fills a mould through an inlet"
