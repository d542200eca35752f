"""Every repository file that the documentation, the studies, the benchmarks, the cases and the code point
to exists, and so does every Markdown heading they (and CHANGELOG.md) link to, and every file or folder a
Markdown link or image of the documentation names, relative to the page it is on."""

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
    files = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "docs" / "howto").glob("*.md")),
             *sorted((ROOT / "studies").glob("*")),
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


# a pointer to a heading of a Markdown file: docs/method.md#solvent-viscosity, [...](walls.md#stl-moulds), [...](#x)
ANCHOR = re.compile(r"\]\(((?:[\w.-]+/)*[\w.-]+\.md)?#([\w-]+)\)|(?<![\w./-])((?:[\w.-]+/)*[\w.-]+\.md)#([\w-]+)")
FENCE = re.compile(r"^\s*(```|~~~)")
HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")


def github_anchors(markdown: str) -> set[str]:
    """The anchors GitHub gives a file's headings: lowercase, punctuation dropped but '-' and '_', spaces
    to '-', a repeated one numbered -1, -2, ...; lines in fenced code are not headings."""
    anchors: set[str] = set()
    seen: dict[str, int] = {}
    fenced = False
    for line in markdown.splitlines():
        if FENCE.match(line):
            fenced = not fenced
            continue
        match = None if fenced else HEADING.match(line)
        if match:
            slug = re.sub(r"[^\w\- ]", "", match.group(2).lower()).replace(" ", "-")
            count = seen.get(slug, 0)
            seen[slug] = count + 1
            anchors.add(slug if count == 0 else f"{slug}-{count}")
    return anchors


def test_every_heading_pointed_to_exists():
    anchors: dict[Path, set[str]] = {}
    missing = []
    for source in [*_sources(), ROOT / "CHANGELOG.md"]:
        for line_no, line in enumerate(source.read_text(encoding="utf-8").splitlines(), 1):
            for link_file, link_anchor, bare_file, bare_anchor in ANCHOR.findall(line):
                name, anchor = (link_file, link_anchor) if link_anchor else (bare_file, bare_anchor)
                if not name:
                    target = source
                else:
                    candidates = [source.parent / name, ROOT / name]
                    target = next((c for c in candidates if c.is_file()), None)
                where = f"{source.relative_to(ROOT)}:{line_no}: {name}#{anchor}"
                if target is None:
                    missing.append(f"{where} (no such file)")
                    continue
                target = target.resolve()
                if target not in anchors:
                    anchors[target] = github_anchors(target.read_text(encoding="utf-8"))
                if anchor not in anchors[target]:
                    missing.append(f"{where} (no such heading)")
    assert not missing, "\n".join(missing)


# a Markdown link or image: [text](target) or ![text](target), the text possibly over a line break
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


def _outside_fences(markdown: str) -> str:
    """The text with the lines of fenced code blanked (their line count kept)."""
    lines, fenced = [], False
    for line in markdown.splitlines():
        if FENCE.match(line):
            fenced = not fenced
            lines.append("")
            continue
        lines.append("" if fenced else line)
    return "\n".join(lines)


def test_every_link_target_exists():
    """A link's file or folder exists where GitHub looks for it: relative to the page (docs/howto/x.md's
    `../walls.md` is docs/walls.md), not to the repository root."""
    missing = []
    for source in [f for f in [*_sources(), ROOT / "CHANGELOG.md"] if f.suffix == ".md"]:
        text = _outside_fences(source.read_text(encoding="utf-8"))
        for m in LINK.finditer(text):
            target = m.group(1)
            if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
                continue  # a web address, mailto:, or a heading of the page itself (checked above)
            path = target.split("#", 1)[0]
            if not (source.parent / path).exists():
                line_no = text.count("\n", 0, m.start()) + 1
                missing.append(f"{source.relative_to(ROOT)}:{line_no}: {target}")
    assert not missing, "\n".join(missing)


VALIDATION = ROOT / "docs" / "validation.md"
# a reproducing command in backticks: a pytest selection, a study script or a csph subcommand
REPRODUCING = re.compile(r"`(?:[A-Z_]+=\S+\s+)*(?:pytest\s+\S|python studies/\w+\.py|csph \w)[^`]*`")
OPENING_FENCE = re.compile(r"^\s*(```|~~~)\s*([\w+-]*)")


def validation_summary_rows(markdown: str) -> list[list[str]]:
    """The cells of each body row of the table before the first `##` heading (its header and rule left out)."""
    head = markdown.split("\n## ", 1)[0]
    rows = [line for line in head.splitlines() if line.startswith("|")]
    return [[c.strip() for c in row.strip().strip("|").split("|")] for row in rows[2:]]


def level_two_sections(markdown: str) -> dict[str, list[str]]:
    """Each `##` heading's lines up to the next `##` heading (its `###` subsections included), the tags of
    the fenced blocks they open: {heading: [tag, ...]}; lines in fenced code are not headings."""
    sections: dict[str, list[str]] = {}
    current, fence = None, None
    for line in markdown.splitlines():
        m = OPENING_FENCE.match(line)
        if fence is not None:
            if m and m.group(1) == fence:
                fence = None
            continue
        if m:
            fence = m.group(1)
            if current is not None:
                sections[current].append(m.group(2).lower())
        elif line.startswith("## "):
            current = line[3:].strip()
            sections[current] = []
    return sections


def test_every_row_of_the_validation_summary_names_a_reproducing_command():
    rows = validation_summary_rows(VALIDATION.read_text(encoding="utf-8"))
    assert len(rows) >= 10, rows
    widths = {len(row): row for row in rows}
    assert len(widths) == 1, f"rows with different numbers of cells: {widths}"
    without = [" | ".join(row) for row in rows if not any(REPRODUCING.search(cell) for cell in row)]
    assert not without, "summary rows without a reproducing command (`pytest ...`, `python studies/...`, `csph ...`):\n" \
        + "\n".join(without)
    long = [cell for row in rows for cell in row if len(cell) > 90]
    assert not long, "summary cells over 90 characters:\n" + "\n".join(long)


def test_every_section_of_the_validation_page_shows_a_sh_block():
    sections = level_two_sections(VALIDATION.read_text(encoding="utf-8"))
    assert len(sections) >= 10, list(sections)
    without = [heading for heading, tags in sections.items() if "sh" not in tags]
    assert not without, "validation.md sections without a fenced sh block: " + ", ".join(without)


def test_the_validation_page_checks_read_what_they_should():
    page = """# T

| reference | case | figure | target | reproduce |
|---|---|---|---|---|
| a | b | 1 % | 2 % | `pytest -k a tests/test_x.py` |
| | c | 2 % | - | `python studies/x.py --n 2` |
| d | e | 3 % | - | `pytest` (all of it) |

## One

```sh
pytest -k a
```

## Two

```python
x = 1
```

```
## not a heading
```

### Two's part
"""
    rows = validation_summary_rows(page)
    assert [bool(any(REPRODUCING.search(c) for c in row)) for row in rows] == [True, True, False]
    assert level_two_sections(page) == {"One": ["sh"], "Two": ["python", ""]}
