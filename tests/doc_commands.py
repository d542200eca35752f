"""The shell commands that the documentation shows, and a check of each against the repository, without running
any of them (tests/test_doc_commands.py).

Commands are read from README.md, docs/*.md (not docs/case-reference.md, which is generated), the how-to
guides docs/howto/*.md and the READMEs of studies/ and benchmarks/:

- every line of a fenced code block marked sh, bash or shell, and every `$ ` line of one marked console;
- the lines of an untagged fenced block, and of an indented code block, that start with a command (`csph `,
  `python `, `mpiexec`, `pytest`, `pip`, `srun`, `sbatch`, `$ `, after any `VAR=value` assignments);
- every inline code span that starts with `csph `, `python studies/`, `python benchmarks/`, `python -m `,
  `mpiexec` or `pytest` (after any `VAR=value` assignments).

A line ending in a backslash continues on the next; a `$ ` prompt is dropped; `#` starts a comment. What is
checked:

- `csph SUBCOMMAND ...` (also after `mpiexec -n N`, and `python -m csph`): the subcommand exists and every
  option is one of its own (read from the typer app); a `--set PATH=VALUE` or `--vary KEY=V1,V2` given with a
  case file cases/*.yaml applies (csph.case.loader.load_case and csph.case.checks.check_case, which validate
  the case without building it); the path of any other override is a field of the case schema;
- `python studies/X.py` and `python benchmarks/X.py`: the script exists and each option is in one of its
  add_argument calls; `python -m MODULE`: a module of the repository exists;
- `pytest PATH[::NAME] [-k EXPR] [-m EXPR]`: the files and tests exist, -k selects a test, -m names markers;
- every case file cases/*.yaml named exists.

Other commands (pip, srun, sbatch, a cluster script's shell) are checked only for shell syntax. So is every
command of a block whose fence follows the line `<!-- doc-commands: not checked (why) -->`.

csph_call reads the words of a csph command as its typer app does (tests/test_doc_commands_run.py, which runs the
commands, reads them with it too).

Placeholders are tolerated: a word in capitals (CASE, RUN, N), `...`, `<...>`, a bracketed optional part
`[--flag VALUE]` (its options are checked; `[...]` and `a | b` alternatives inside brackets are allowed).
An override or a vary that holds a placeholder is not loaded.
"""

from __future__ import annotations

import ast
import functools
import json
import re
import shlex
import tomllib
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from csph.case.checks import check_case
from csph.case.loader import load_case
from csph.errors import CaseError, CsphError
from csph.study import parse_vary

ROOT = Path(__file__).resolve().parents[1]
GENERATED = {"docs/case-reference.md"}
# case files of a user's own that the docs name as examples (as in tests/test_docs.py)
NOT_IN_THE_REPOSITORY = {"cases/fill.yaml"}
# scripts that pass the arguments after `--` on to csph
PASSES_ON_TO_CSPH = {"benchmarks/side_by_side.py"}
EXEMPT = re.compile(r"<!--\s*doc-commands:\s*not checked\b.*-->")

SHELL_TAGS = {"sh", "bash", "shell", "console"}
COMMAND_START = re.compile(r"(?:csph|python3?|mpiexec|pytest|pip|srun|sbatch)(?:\s|$)")
INLINE_START = re.compile(r"(?:csph |python3? (?:studies/|benchmarks/|-m )|mpiexec(?:\s|$)|pytest(?:\s|$))")
ENV = re.compile(r"^(?:[A-Za-z_]\w*=\S*\s+)+")
FENCE = re.compile(r"^(\s*)(`{3,}|~{3,})\s*([\w+-]*)")
INLINE = re.compile(r"(?<!`)`([^`]+)`(?!`)")
PLACEHOLDER = re.compile(r"^(?:[A-Z][A-Z0-9_]*|\.\.\.|<.*>|\[.*\])$")
# a placeholder inside an override's text: a word in capitals, an ellipsis or an <angle> part
PLACEHOLDER_IN = re.compile(r"(?<![\w.])[A-Z][A-Z0-9_]*(?![\w])|\.\.\.|<[^>]*>")
CASE_PATH = re.compile(r"(?<![\w./-])(cases/[\w./-]*\.yaml)")
SEPARATORS = {"&&", "||", ";", "|"}


@dataclass
class Command:
    source: str  # the doc file, relative to the repository
    line: int  # where the command starts
    text: str  # the command as one line (continuations joined)
    where: str  # "block" or "inline"
    exempt: bool = False  # the block carries a doc-commands: not checked marker
    shown: str = ""  # in a console block, the output the doc shows after the command (up to the next prompt)

    def __str__(self) -> str:
        return f"{self.source}:{self.line}: {self.text}"


def doc_files() -> list[Path]:
    files = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "docs" / "howto").glob("*.md")),
             ROOT / "studies" / "README.md", ROOT / "benchmarks" / "README.md"]
    return [f for f in files if f.relative_to(ROOT).as_posix() not in GENERATED]


# --- reading the commands ------------------------------------------------------------------------------


def _logical_lines(lines: list[tuple[int, str]]) -> list[tuple[int, str]]:
    """Join backslash continuations and drop `$ ` prompts: [(first line number, text)]."""
    out: list[tuple[int, str]] = []
    pending: tuple[int, str] | None = None
    for no, raw in lines:
        text = raw.strip()
        if pending is None and text.startswith("$ "):
            text = text[2:].strip()
        if pending is not None:
            text = pending[1] + " " + text
            no = pending[0]
            pending = None
        if text.endswith("\\"):
            pending = (no, text[:-1].rstrip())
            continue
        out.append((no, text))
    if pending is not None:
        out.append(pending)
    return out


def _starts_a_command(text: str) -> bool:
    return text.startswith("$ ") or bool(COMMAND_START.match(ENV.sub("", text)))


def commands_in_text(text: str, source: str = "doc.md") -> list[Command]:
    """The commands of one markdown text, in the order they appear."""
    lines = text.splitlines()
    commands: list[Command] = []
    prose: list[str] = []  # the text outside fenced blocks, line by line (a fence's lines left blank)
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            prose.append(lines[i])
            i += 1
            continue
        indent, fence, tag = m.group(1), m.group(2), m.group(3).lower()
        previous = next((lines[j] for j in range(i - 1, -1, -1) if lines[j].strip()), "")
        exempt = bool(EXEMPT.search(previous))
        start = i
        i += 1
        body: list[tuple[int, str]] = []
        while i < len(lines) and not lines[i].strip().startswith(fence[0] * len(fence)):
            body.append((i + 1, lines[i].removeprefix(indent)))
            i += 1
        prose.extend([""] * (i - start + 1))
        i += 1
        if tag == "console":  # the commands are the lines after a `$ ` prompt (the rest is their output)
            kept, continued = [], False
            for no, t in body:
                if continued or t.strip().startswith("$ "):
                    kept.append((no, t))
                continued = (continued or t.strip().startswith("$ ")) and t.rstrip().endswith("\\")
            chosen = _logical_lines(kept)
            prompts = {no for no, _ in kept}  # the lines of the commands, continuations included
            starts = [no for no, _ in chosen]
            for k, (no, t) in enumerate(chosen):  # its output: the lines up to the next command's
                end = starts[k + 1] if k + 1 < len(starts) else body[-1][0] + 1
                shown = "\n".join(b for n, b in body if no < n < end and n not in prompts).strip()
                commands.append(Command(source, no, t, "block", exempt, shown))
            continue
        if tag in SHELL_TAGS:
            chosen = [(no, t) for no, t in _logical_lines(body) if t and not t.startswith("#")]
        elif tag == "":
            chosen = [(no, t) for no, t in _logical_lines(body) if _starts_a_command(t)]
        else:
            continue
        commands += [Command(source, no, t, "block", exempt) for no, t in chosen]
    # indented code blocks: lines of four spaces' indent after a blank line (or after another such line)
    indented: list[tuple[int, str]] = []
    for k, line in enumerate(prose):
        is_code = line.startswith("    ") and line.strip() and (k == 0 or not prose[k - 1].strip()
                                                                 or (indented and indented[-1][0] == k))
        if is_code:
            indented.append((k + 1, line))
    for no, t in _logical_lines(indented):
        if _starts_a_command(t):
            commands.append(Command(source, no, t, "block"))
    # inline code spans, which may run over a line break
    joined = "\n".join(prose)
    for m in INLINE.finditer(joined):
        span = " ".join(m.group(1).split())
        if INLINE_START.match(ENV.sub("", span) + " "):
            commands.append(Command(source, joined.count("\n", 0, m.start()) + 1, span, "inline"))
    return sorted(commands, key=lambda c: c.line)


def commands_in(path: Path) -> list[Command]:
    return commands_in_text(path.read_text(encoding="utf-8"), path.relative_to(ROOT).as_posix())


# --- tokens ----------------------------------------------------------------------------------------------


@dataclass
class Token:
    text: str  # brackets of an optional part removed
    optional: bool  # inside [ ... ]


def _unbracket(raw: str) -> str:
    t = raw
    while t.startswith("[") and t.count("[") > t.count("]"):
        t = t[1:]
    while t.endswith("]") and t.count("]") > t.count("["):
        t = t[:-1]
    if t.startswith("[") and t.endswith("]") and (t[1:2] == "-" or t[1:-1] == "..."):
        t = t[1:-1]
    return t


def split_commands(text: str) -> list[list[Token]]:
    """The simple commands of a shell line (split at &&, ||, ; and |, outside an optional part's brackets);
    raises ValueError where the line does not split as shell words."""
    words = []
    for w in shlex.split(text, comments=True):
        words += [w[:-1], ";"] if w.endswith(";") and len(w) > 1 else [w]  # `then;` as the shell reads it
    out: list[list[Token]] = [[]]
    depth = 0
    for w in words:
        if w in SEPARATORS and depth == 0:
            out.append([])
            continue
        opens = w.startswith("[") and (w.count("[") > w.count("]") or _unbracket(w) != w)
        optional = depth > 0 or opens
        depth = max(0, depth + w.count("[") - w.count("]"))
        if w == "|":
            continue  # alternatives inside brackets
        out[-1].append(Token(_unbracket(w), optional))
    return [c for c in out if c]


def is_placeholder(word: str) -> bool:
    return bool(PLACEHOLDER.match(word))


def _strip_env(tokens: list[Token]) -> list[Token]:
    k = 0
    while k < len(tokens) and re.match(r"^[A-Za-z_]\w*=", tokens[k].text):
        k += 1
    return tokens[k:]


# --- what the checks read: the CLI, the scripts, the tests ---------------------------------------------


@functools.cache
def cli() -> tuple[dict, dict]:
    """({subcommand: {option string: click parameter}}, {global option string: parameter}) of csph."""
    import typer

    from csph.cli import app

    group = typer.main.get_command(app)

    def options(params) -> dict:
        out = {"--help": None}
        for p in params:
            if p.param_type_name == "option":
                for o in (*p.opts, *p.secondary_opts):
                    out[o] = p
        return out

    return {name: options(c.params) | {"": c} for name, c in group.commands.items()}, options(group.params)


def _takes_value(param) -> bool:
    return param is not None and not param.is_flag and not param.count


@dataclass
class Option:
    flag: str  # as given (`--set`, `-o`)
    name: str  # the click parameter's name (`set_`, `output`)
    value: Token | None  # None for a flag, or an option whose value is missing
    optional: bool


@dataclass
class CsphCall:
    """The words of a `csph ...` command, read as its typer app reads them."""

    global_options: list[str] = field(default_factory=list)
    name: str | None = None  # the subcommand; None when there is none or it is a placeholder (COMMAND)
    positional: list[Token] = field(default_factory=list)
    options: list[Option] = field(default_factory=list)
    unknown: list[str] = field(default_factory=list)  # options the subcommand does not have
    missing_value: bool = False  # an option that takes a value is the last word

    def values(self, name: str) -> list[Token]:
        return [o.value for o in self.options if o.name == name and o.value is not None]

    def case(self) -> str | None:
        """The case file the command names (its CASE argument, or bench's --case)."""
        commands, _ = cli()
        params = commands[self.name][""].params if self.name in commands else []
        case_param = next((p for p in params if p.name == "case"), None)
        if case_param is not None and case_param.param_type_name == "argument":
            return self.positional[0].text if self.positional else None
        if case_param is not None and self.values("case"):
            return self.values("case")[0].text
        return None

    def required_arguments(self) -> int:
        commands, _ = cli()
        params = commands[self.name][""].params if self.name in commands else []
        return sum(1 for p in params if p.param_type_name == "argument" and p.required)


def csph_call(tokens: list[Token]) -> CsphCall:
    """Read the words after `csph`: options before the subcommand, the subcommand, its arguments and options."""
    commands, _ = cli()
    call = CsphCall()
    k = 0
    while k < len(tokens) and tokens[k].text.startswith("-"):
        call.global_options.append(tokens[k].text)
        k += 1
    if k == len(tokens) or is_placeholder(tokens[k].text) or tokens[k].text not in commands:
        call.name = None if k == len(tokens) or is_placeholder(tokens[k].text) else tokens[k].text
        return call
    call.name = tokens[k].text
    options = commands[call.name]
    rest = tokens[k + 1:]
    j = 0
    while j < len(rest):
        t = rest[j]
        j += 1
        if not t.text.startswith("-") or t.text == "-" or re.match(r"^-\d", t.text):
            call.positional.append(t)
            continue
        flag, eq, value = t.text.partition("=") if t.text.startswith("--") else (t.text, "", "")
        if flag not in options:
            call.unknown.append(flag)
            continue
        param = options[flag]
        given: Token | None = None
        if _takes_value(param):
            if eq:
                given = Token(value, t.optional)
            elif j < len(rest):
                given, j = Token(rest[j].text, t.optional), j + 1
            else:
                call.missing_value = True
        call.options.append(Option(flag, param.name if param is not None else "help", given, t.optional))
    return call


@functools.cache
def script_options(script: str) -> frozenset[str]:
    """The option strings of a script's add_argument calls; of a script without argparse, the strings in it
    that look like an option (`"--check" in argv`)."""
    tree = ast.parse((ROOT / script).read_text(encoding="utf-8"))
    found = {"-h", "--help"}
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "attr", None) == "add_argument"]
    for arg in [a for c in calls for a in c.args] if calls else ast.walk(tree):
        if isinstance(arg, ast.Constant) and isinstance(arg.value, str) and re.fullmatch(r"--?[A-Za-z][\w-]*",
                                                                                        arg.value):
            found.add(arg.value)
    return frozenset(found)


@dataclass(frozen=True)
class TestItem:
    file: str
    cls: str
    name: str
    words: tuple[str, ...]  # what -k matches: its names, its marks, its parametrize decorators' text


@functools.cache
def test_items(file: str) -> tuple[TestItem, ...]:
    """The test functions of a test file. A parametrized one's ids may come from a list or a dict's keys
    defined anywhere in the module: its words include the module's short strings."""
    source = (ROOT / file).read_text(encoding="utf-8")
    tree = ast.parse(source)
    strings = tuple({n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str)
                     and re.fullmatch(r"[\w.+-]{1,80}", n.value)})
    items = []

    def add(node, cls: str) -> None:
        decorators = " ".join(ast.get_source_segment(source, d) or "" for d in node.decorator_list)
        words = (Path(file).name, "tests", cls, node.name, decorators)
        items.append(TestItem(file, cls, node.name, words + strings if "parametrize" in decorators else words))

    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name.startswith("test"):
            add(node, "")
        elif isinstance(node, ast.ClassDef) and node.name.startswith("Test"):
            for sub in node.body:
                if isinstance(sub, (ast.FunctionDef, ast.AsyncFunctionDef)) and sub.name.startswith("test"):
                    add(sub, node.name)
    return tuple(items)


@functools.cache
def markers() -> frozenset[str]:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    declared = config["tool"]["pytest"]["ini_options"].get("markers", [])
    return frozenset(m.split(":")[0].split("(")[0].strip() for m in declared) | {"skip", "skipif", "xfail",
                                                                                  "parametrize", "timeout"}


_K_WORD = re.compile(r"\(|\)|[\w:+\-.\[\]\\/]+")


def keyword_selects(expr: str, item: TestItem) -> bool:
    """pytest's -k: each word a case-insensitive substring of one of the item's names (and/or/not, brackets)."""
    python = []
    for w in _K_WORD.findall(expr):
        if w in ("(", ")", "and", "or", "not"):
            python.append(w)
        else:
            python.append(str(any(w.lower() in s.lower() for s in item.words)))
    return bool(eval(" ".join(python), {"__builtins__": {}}))  # only True, False, and, or, not, ( and )


@functools.cache
def _schema() -> dict:
    from csph.case.schema import json_schema

    return json_schema()


def schema_has_path(dotted_path: str) -> bool:
    """Whether a dotted override path (walls.0.open) names a field of the case schema, in some member of
    each union on the way: for an override with no case to load it on."""
    definitions = _schema().get("$defs", {})

    def members(node: dict) -> list[dict]:
        if "$ref" in node:
            return members(definitions[node["$ref"].rsplit("/", 1)[-1]])
        alternatives = [n for key in ("oneOf", "anyOf", "allOf") for n in node.get(key, [])]
        return [m for n in alternatives for m in members(n)] if alternatives else [node]

    here = [_schema()]
    for segment in dotted_path.split("."):
        below = []
        for node in (m for n in here for m in members(n)):
            if segment.isdigit() and "items" in node:
                below.append(node["items"])
            elif segment in node.get("properties", {}):
                below.append(node["properties"][segment])
            elif isinstance(node.get("additionalProperties"), dict):
                below.append(node["additionalProperties"])
        if not below:
            return False
        here = below
    return True


@functools.cache
def load_problems(case: str, overrides: tuple[str, ...]) -> tuple[str, ...]:
    """What load_case and check_case (as csph validate and run call them, before building any particle) say
    of a case with these overrides: empty when it loads and has no errors."""
    try:
        errors, _ = check_case(load_case(ROOT / case, overrides))
        if errors:
            raise CaseError(errors)
    except CaseError as e:
        return tuple(m.replace(str(ROOT) + "/", "") for m in e.messages)
    except Exception as e:  # noqa: BLE001 - an override the loader did not anticipate is a finding too
        return (f"load_case raised {type(e).__name__}: {e}",)
    return ()


# --- the checks ----------------------------------------------------------------------------------------


@dataclass
class Checker:
    """Checks commands; `problems` collects what is wrong, `counts` what was checked, by kind."""

    problems: list[str] = field(default_factory=list)
    counts: Counter = field(default_factory=Counter)

    def check(self, command: Command) -> None:
        before = len(self.problems)
        try:
            simple = split_commands(command.text)
        except ValueError as e:
            self.problems.append(f"{command}\n    does not split as shell words: {e}")
            return
        self.counts["commands"] += 1
        for tokens in simple:
            if command.exempt:
                self.counts["syntax only (marked not checked)"] += 1
                continue
            self._case_paths(tokens)
            self._dispatch(_strip_env(tokens))
        self.problems[before:] = [f"{command}\n    {p}" for p in self.problems[before:]]

    def _case_paths(self, tokens: list[Token]) -> None:
        for t in tokens:
            for path in CASE_PATH.findall(t.text):
                self.counts["case paths"] += 1
                if path not in NOT_IN_THE_REPOSITORY and not (ROOT / path).is_file():
                    self.problems.append(f"no case file {path}")

    def _dispatch(self, tokens: list[Token]) -> None:
        if not tokens:
            return
        program = tokens[0].text
        words = [t.text for t in tokens]
        if program == "csph":
            self._csph(tokens[1:])
        elif program == "mpiexec":
            self.counts["mpiexec"] += 1
            k = 1
            while k < len(tokens) and tokens[k].text.startswith("-"):
                k += 2 if tokens[k].text in ("-n", "-np", "-ppn", "-hosts", "-f", "-hostfile", "-env") else 1
            self._dispatch(tokens[k:])
        elif program in ("python", "python3") and len(words) > 1 and words[1] == "-m" and len(words) > 2:
            module = words[2]
            if module == "pytest":
                self._pytest(tokens[3:])
            elif module == "csph":
                self._csph(tokens[3:])
            elif module.split(".")[0] in ("csph", "tests", "studies", "benchmarks"):
                self.counts["python -m (a module of the repository)"] += 1
                base = ROOT / module.replace(".", "/")
                file = next((f for f in (base.with_suffix(".py"), base / "__main__.py") if f.is_file()), None)
                if file is None:
                    self.problems.append(f"no module {module} in the repository")
                else:
                    self._options(file.relative_to(ROOT).as_posix(), tokens[3:])
            else:
                self.counts["syntax only"] += 1
        elif program in ("python", "python3") and len(words) > 1 and re.match(r"(studies|benchmarks)/", words[1]):
            self._script(tokens[1:])
        elif program == "pytest":
            self._pytest(tokens[1:])
        else:
            self.counts["syntax only"] += 1

    def _csph(self, tokens: list[Token]) -> None:
        self.counts["csph"] += 1
        commands, global_options = cli()
        call = csph_call(tokens)
        for flag in call.global_options:
            if flag not in global_options:
                self.problems.append(f"csph has no option {flag} before the subcommand "
                                     f"(it has {', '.join(sorted(global_options))})")
        if call.name is None:
            return
        if call.name not in commands:
            self.problems.append(f"csph has no subcommand {call.name!r} (it has {', '.join(sorted(commands))})")
            return
        for flag in call.unknown:
            self.problems.append(f"csph {call.name} has no option {flag} (it has "
                                 f"{', '.join(sorted(o for o in commands[call.name] if o))})")
        case = call.case()
        sets, varies = call.values("set_"), call.values("vary")
        if case and CASE_PATH.fullmatch(case) and (ROOT / case).is_file():
            self._overrides(case, sets, varies)
        else:  # a restart, or a case that is a placeholder or not the repository's
            self._paths([s.text for s in sets] + [v.text for v in varies])

    def _paths(self, overrides: list[str]) -> None:
        """The paths of overrides that are not loaded name fields of the case schema."""
        for text in overrides:
            path = text.split("=", 1)[0]
            if "=" not in text or PLACEHOLDER_IN.search(path):
                continue
            self.counts["override paths checked against the schema"] += 1
            if not schema_has_path(path):
                self.problems.append(f"--set {text}: {path} is not a field of a case (csph schema)")

    def _overrides(self, case: str, sets: list[Token], varies: list[Token]) -> None:
        usable = [s for s in sets if not PLACEHOLDER_IN.search(s.text)]
        self.counts["overrides with a placeholder, not loaded"] += len(sets) - len(usable)
        self._paths([s.text for s in sets if PLACEHOLDER_IN.search(s.text)])
        required = tuple(s.text for s in usable if not s.optional)
        trials = [required] + [required + (s.text,) for s in usable if s.optional]
        for vary in varies:
            if PLACEHOLDER_IN.search(vary.text):
                self.counts["varies with a placeholder, not loaded"] += 1
                self._paths([vary.text])
                continue
            try:
                [(key, values)] = parse_vary([vary.text])
            except CsphError as e:  # a malformed --vary
                self.problems.append(str(e))
                continue
            self.counts["varies loaded"] += 1
            trials += [required + (f"{key}={json.dumps(v)}",) for v in values]
        self.counts["overrides loaded"] += len(usable)
        for overrides in trials:
            self.counts["case loads"] += 1
            for message in load_problems(case, overrides):
                self.problems.append(f"{case} with {' '.join('--set ' + o for o in overrides)}: {message}")

    def _script(self, tokens: list[Token]) -> None:
        self.counts["python scripts"] += 1
        script = tokens[0].text
        if not (ROOT / script).is_file():
            self.problems.append(f"no script {script}")
            return
        self._options(script, tokens[1:])

    def _options(self, script: str, tokens: list[Token]) -> None:
        """A script's options (those before a `--`) are in its add_argument calls."""
        options = script_options(script)
        for j, t in enumerate(tokens):
            if t.text == "--":
                if script in PASSES_ON_TO_CSPH:
                    self._csph(tokens[j + 1:])
                break
            if t.text.startswith("-") and not re.match(r"^-\d", t.text):
                flag = t.text.split("=", 1)[0]
                if flag not in options:
                    self.problems.append(f"{script} has no option {flag} (it has {', '.join(sorted(options))})")
                elif flag == "--set" and j + 1 < len(tokens):  # the scripts' --set is a case override
                    self._paths([t.text.split("=", 1)[1] if "=" in t.text else tokens[j + 1].text])

    def _pytest(self, tokens: list[Token]) -> None:
        self.counts["pytest"] += 1
        takes_value = {"-k", "-m", "-n", "-p", "-c", "-o", "-W", "--timeout", "--dist", "--maxfail", "--deselect",
                       "--ignore", "--durations", "--basetemp", "--junitxml", "--rootdir", "--hypothesis-profile"}
        paths: list[str] = []
        keyword = marks = None
        j = 0
        while j < len(tokens):
            t = tokens[j].text
            j += 1
            if t.startswith("-"):
                if t in takes_value and j < len(tokens):
                    value, j = tokens[j].text, j + 1
                    if t == "-k":
                        keyword = value
                    elif t == "-m":
                        marks = value
            elif not is_placeholder(t):
                paths.append(t)
        files: list[str] = []
        for p in paths:
            file, _, name = p.partition("::")
            if not (ROOT / file).exists():
                self.problems.append(f"no test file {file}")
                continue
            files += [file] if file.endswith(".py") else [f.relative_to(ROOT).as_posix()
                                                          for f in sorted((ROOT / file).rglob("test_*.py"))]
            if name:
                parts = [n.split("[")[0] for n in name.split("::")]
                items = test_items(file)
                found = any((i.cls, i.name) == (parts[0], parts[1]) if len(parts) == 2 else i.name == parts[0]
                            or i.cls == parts[0] for i in items)
                if not found:
                    self.problems.append(f"no test {name} in {file}")
        if marks is not None:
            for word in re.findall(r"\w+", marks):
                if word not in ("and", "or", "not") and word not in markers():
                    self.problems.append(f"-m {marks!r}: no marker {word!r} in pyproject.toml "
                                         f"(it has {', '.join(sorted(markers()))})")
        if keyword is not None:
            pool = files or [f.relative_to(ROOT).as_posix() for f in sorted((ROOT / "tests").glob("test_*.py"))]
            items = [i for f in pool for i in test_items(f)]
            try:
                selected = [i for i in items if keyword_selects(keyword, i)]
            except SyntaxError:
                self.problems.append(f"-k {keyword!r} is not a keyword expression")
                return
            if not selected:
                self.problems.append(f"-k {keyword!r} selects no test in {' '.join(files) or 'tests/'}")
