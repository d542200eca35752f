"""Every shell command that README.md, docs/ and the READMEs of studies/ and benchmarks/ show is a real
command: its csph subcommand and options exist, its --set overrides and --vary values apply to the case it
names, its scripts, options, tests and case files exist (tests/doc_commands.py reads and checks them, running
none)."""

from __future__ import annotations

import pytest

from tests.doc_commands import ROOT, Checker, commands_in, commands_in_text, doc_files, split_commands


@pytest.mark.parametrize("doc", doc_files(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_command_in_the_doc_is_a_real_one(doc):
    checker = Checker()
    for command in commands_in(doc):
        checker.check(command)
    assert not checker.problems, f"{len(checker.problems)} documented commands are wrong:\n" + "\n".join(
        checker.problems)


def test_the_docs_show_commands_of_every_kind():
    checker = Checker()
    for doc in doc_files():
        for command in commands_in(doc):
            checker.check(command)
    for kind in ("csph", "python scripts", "pytest", "mpiexec", "case loads", "syntax only"):
        assert checker.counts[kind] > 0, (kind, checker.counts)


DOC = """\
Run `csph run cases/quickstart.yaml --set time.end=0.2` or
`csph run cases/quickstart.yaml
--set time.ned=0.2`.

```sh
$ csph validate cases/quickstart.yaml --no-such-flag
csph run cases/quickstart.yaml \\
    --set "walls.0.open=[+y]" --set particles.spacing=SPACING   # a placeholder: not loaded
csph frobnicate CASE
mpiexec -n N csph run CASE [--output DIR] [--overwrite] [--set PATH=VALUE ...]
csph study cases/taylor_green.yaml --vary particles.spacing=0.04,oops [-o DIR]
csph run cases/no_such_case.yaml
pip install -e ".[mpi]" && pytest tests/test_docs.py::test_no_such_test -k every_repository
```

```
a directory listing, not a command
python benchmarks/side_by_side.py --base main --no-such-option -- bench --case cases/quickstart.yaml --stpes 5
pytest -m "slow or flaky" -k "nothing_is_named_like_this"
```

<!-- doc-commands: not checked (cluster script) -->
```bash
srun csph run cases/fill.yaml --made-up
csph run --made-up
```

    python studies/no_such_study.py --across 4

```console
$ csph info RUN --tial 3
csph 0.1.0 --debug (what it printed, not a command)
$ csph measure \\
    RUN --bad
```

Then `csph validate cases/quickstart.yaml --set "fluid_blocks.0.max=[2.0, 0.2, 0.4]"` (outside the box)
and `csph restart RUN --set time.ned=1 --set time.end=VALUE`.
"""


def test_the_checker_finds_what_is_wrong():
    commands = commands_in_text(DOC, "doc.md")
    assert [(c.line, c.where) for c in commands] == [
        (1, "inline"), (2, "inline"), (6, "block"), (7, "block"), (9, "block"), (10, "block"), (11, "block"),
        (12, "block"), (13, "block"), (18, "block"), (19, "block"), (24, "block"), (25, "block"), (28, "block"),
        (31, "block"), (33, "block"), (37, "inline"), (38, "inline")]
    assert commands[1].text == "csph run cases/quickstart.yaml --set time.ned=0.2"
    assert commands[3].text.startswith('csph run cases/quickstart.yaml --set "walls.0.open=[+y]" --set')
    assert [c.exempt for c in commands].count(True) == 2
    checker = Checker()
    for command in commands:
        checker.check(command)
    text = "\n".join(checker.problems)
    assert checker.problems[0].startswith("doc.md:2: csph run cases/quickstart.yaml --set time.ned=0.2\n")
    wrong = ["no key 'ned' in time", "csph validate has no option --no-such-flag", "no subcommand 'frobnicate'",
             "oops", "no case file cases/no_such_case.yaml", "no test test_no_such_test in tests/test_docs.py",
             "benchmarks/side_by_side.py has no option --no-such-option", "csph bench has no option --stpes",
             "no marker 'flaky'", "-k 'nothing_is_named_like_this' selects no test",
             "no script studies/no_such_study.py", "fluid_blocks.0", "time.ned is not a field of a case",
             "csph info has no option --tial", "csph measure has no option --bad"]
    for w in wrong:
        assert w in text, (w, text)
    assert len(checker.problems) == len(wrong), text
    assert checker.counts["overrides with a placeholder, not loaded"] == 1  # SPACING (CASE is not loaded at all)
    assert checker.counts["syntax only (marked not checked)"] == 2


def test_optional_parts_and_alternatives_split_as_one_command():
    [tokens] = split_commands('csph run CASE [--set a=1 | --set "b=[1, 2]"] [--overwrite] [...]')
    assert [(t.text, t.optional) for t in tokens] == [
        ("csph", False), ("run", False), ("CASE", False), ("--set", True), ("a=1", True), ("--set", True),
        ("b=[1, 2]", True), ("--overwrite", True), ("...", True)]
    assert len(split_commands("pip install -e . && pytest; csph schema | head")) == 4
