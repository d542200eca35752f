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
