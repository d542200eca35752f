"""Every shell command that README.md, docs/ and the READMEs of studies/ and benchmarks/ show is run, cheaply
(tests/doc_commands.py collects them; tests/test_doc_commands.py checks them without running any).

Each runs in a temporary work folder holding copies of cases/, studies/, benchmarks/ and
docs/case-reference.md, the tutorial's mould.yaml, the slot.yaml of docs/stability.md, and the cases the how-to
guides describe without shipping them (the STL guide's open.yaml and inverted.yaml, the melt guide's melt.yaml), so
that nothing is written into the repository:

- `csph ...` in this process (typer's CliRunner, so that the compiled kernels load once). `run`, `study`,
  `preview` and `bench --case` get the case's coarse overrides (tests/coarse_cases.py: its spacing replaces the
  command's, its other fields apply where the command does not set them) and stop after STEPS steps
  (time.max_steps; a restart STEPS steps after its checkpoint; the bench 2 timed steps). A study runs one
  value of each --vary (the largest spacing, the first of the rest), its variant in this process; rheometry
  two steady rates. validate, info, measure, plot, export-vtk and schema run as written. A mention of a
  subcommand without its arguments (`csph restart`) runs `csph restart --help`.
- `mpiexec -n N csph ...` under mpiexec on at most MAX_RANKS ranks, a subprocess with a timeout; one run of
  each shape (subcommand and options).
- `python studies/X.py ...`, `python benchmarks/X.py ...` in this process (runpy, as __main__, on the copy),
  a study at the coarse resolution and early end of SCRIPT_COARSE; those too costly even so run `--help` only and
  are listed in COSTLY with their cost. `python -m MODULE` in a
  subprocess.
- `pytest ...`: one collection of every test, then each documented command line parsed by pytest and applied
  to it (tests/doc_selections_plugin.py), so that a path, -k or -m that selects nothing fails.
- Commands that cannot run here (pip, apt-get, a batch script's shell) are listed in NOT_RUN with the reason;
  the lines of a block marked `<!-- doc-commands: not checked (why) -->` are not run either.

A command that reads a run folder (restart, info, plot, bench --from, a script) runs after the documented
command that writes it: the nearest one before it in its doc, else the first one in its doc, else the first
anywhere. A placeholder stands for something that exists (STAND_IN_CASE, STAND_IN_RUN, STAND_IN: RUN is the
folder the doc's last `csph run` wrote); an override or option whose value is left to the reader
(`--set time.end=VALUE`, `--case ...`) and the optional parts in brackets are left out. The same command, after
these changes, runs once. A failure names the doc, the line and the command, and how it was run.
EXPECTED_EXIT lists the commands the docs show failing; where a console block shows the refusal, the output must
hold its message. A command that sets NUMBA_NUM_THREADS above 1 runs in a subprocess.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from types import SimpleNamespace

import pytest
import yaml

from tests.coarse_cases import COARSE
from tests.doc_commands import (
    PLACEHOLDER_IN,
    ROOT,
    Command,
    Token,
    commands_in,
    csph_call,
    doc_files,
    is_placeholder,
    split_commands,
)

STEPS = 3  # steps of a run (time.max_steps), and of a restart beyond its checkpoint
BENCH_STEPS = ["--steps", "2", "--warmup", "1"]
RHEOMETRY_RATES = ["--rates", "1:100:2"]  # 2 rates of the steady sweeps instead of 17 (the start-ups stay)
MAX_RANKS = 2  # CI has 2 cores
TIMEOUT = 300  # [s] a subprocess's limit
MPIEXEC = shutil.which("mpiexec", path=str(Path(sys.executable).parent)) or shutil.which("mpiexec")
MOULD_MARKER = "<!-- tutorial case: mould.yaml"

# What a placeholder stands for. CASE: a case by subcommand (a study needs a case with a reference, rheometry a
# viscoelastic fluid). RUN, RUN_OR_CHECKPOINT, CHECKPOINT, RUN/...: the folder the doc's last `csph run` wrote,
# or without one a coarse run of STAND_IN_RUN; DIR: runs/DIR; OUT, NAME of tests.coarse_cases: a folder, a case.
STAND_IN_CASE = {"study": "cases/taylor_green.yaml", "rheometry": "mould.yaml"}
DEFAULT_CASE = "cases/quickstart.yaml"
USER_CASES = {"cases/fill.yaml"}  # a user's own case that the docs name as an example: stands in as CASE
STAND_IN_RUN = {"runs/RUN": ("cases/quickstart.yaml", []),
                # a jet whose last 6 snapshots hold fluid (studies/jet_sections.py reads them)
                "runs/JET_RUN": ("cases/jet_coiling_melt.yaml", ["time.max_steps=60", "output.every=1e-4"])}
RUN_FOR_SCRIPT = {"studies/jet_sections.py": "runs/JET_RUN"}  # a script that reads a jet's run
STAND_IN = {"runs/mid_fill/NAME": "runs/mid_fill/two_inlet", "OUT": "out", "NAME": "quickstart", "N": "2"}
# a script's own overrides, so that its runs are coarse (the mid-fill runs take the script's --set)
SCRIPT_ARGS = {"benchmarks/mid_fill_checkpoints.py": ["--set", "particles.spacing=1e-3", "--set",
                                                      f"time.max_steps={STEPS}"],
               # the 1,000-facet mould only, fewer points (the documented 10^5 facets take 12 s)
               "benchmarks/stl_containment_bench.py": ["--facets", "1000", "--points", "20000", "--reference", "200",
                                                       "--steps", "1"]}


def _first(args: list[str], flag: str, default: str | None = None) -> list[str]:
    """[flag, the first value of the doc's last `flag` list], or [flag, default], or []."""
    given = [args[k + 1] for k, a in enumerate(args[:-1]) if a == flag]
    value = given[-1].split(",")[0] if given else default
    return [flag, value] if value is not None else []


# a study script's coarse resolution, early end and first variant, from the doc's options, given after them
# (argparse takes the last)
SCRIPT_COARSE = {
    "studies/hydrostatic_tank.py": lambda args: ["--spacing", "0.04", "--end", "0.5", "--every", "0.25"],
    "studies/dam_break_front.py": lambda args: ["--across", "20", *_first(args, "--gate")],
    # the first reference the doc names (the start-up channel where it names none) at 10 across
    "studies/wall_treatment_accuracy.py": lambda args: ["--across", "10", *_first(args, "--only", "poiseuille")],
    "studies/implicit_viscosity_accuracy.py": lambda args: ["--across", "10", "--multiples", "5"],
    "studies/cylinder_stokes_reference.py": lambda args: ["--cells", "10"],
}

HELP_ARGS = {"benchmarks/side_by_side.py": ["--help", "--"]}  # its --help is read only with a `--`

# documented commands that exit with another code than 0 on purpose, by their text: the docs' examples of a
# mistake and its message (where a console block shows the message, it must be in the output: _shown_message)
EXPECTED_EXIT = {
    "csph validate mould.yaml --set inlets.0.centre=[0.02, 0.02]": 2,
    "csph plot runs/xpp_melt --field tau_xx_2": 2,
    "csph study cases/two_inlet.yaml --vary particles.spacing=1e-3,5e-4": 2,
    "csph validate cases/stl_mould.yaml --set walls.0.scale=1": 2,
    "csph validate open.yaml": 2,
    "csph validate inverted.yaml": 2,
    "csph validate cases/stl_mould.yaml --set particles.spacing=2e-3 --set inlets.0.centre=[0.045, 0.015, 0.04]": 2,
    "csph validate melt.yaml --set fluid.modes.1.modulus=30": 2,
}

# Commands that do not run here, by a pattern of their text (each must match a documented command).
NOT_RUN = {
    r"^pip install\b": "installs packages (network, changes the environment); CI's fresh virtual environment is "
                       "this step",
    r"^sudo apt-get\b": "installs system packages as root",
    r"^python -c .*from tests\.test_validation import": "calls a helper of tests/test_validation.py at a finer "
                                                         "resolution than CI's; the pytest selection shown with it runs "
                                                         "the same helper",
    r"^python3? -m venv\b": "makes a virtual environment; the tests run in one",
    r"^(source|\.) \S*activate$": "activates a virtual environment; the tests run in one",
    r"^export NUMBA_NUM_THREADS=\$SLURM_CPUS_PER_TASK$": "sets a batch job's variable",
    r"^mkdir moulds$|^cd moulds$": "makes and enters the tutorial's work folder; each test works in a temporary "
                                   "folder of its own",
    r"^if\b|^then$|^else$|^fi$|^grep -q finished:|^sbatch\b":
        "the shell of a batch script (its csph lines run)",
    r"^python -c import h5py; print\(h5py\.get_config\(\)\.mpi\)": "checks the parallel h5py that the recipe "
                                                                    "above it builds against the system's MPI",
    r"^mpiexec -n 2 csph run case\.yaml$": "the parallel-HDF5 recipe's own case under the system's mpiexec "
                                           "(/usr/bin/mpiexec); the same command shape runs as "
                                           "`mpiexec -n 2 csph run mould.yaml ...` (docs/tutorial.md)",
}

# Commands too costly for CI: only their `--help` runs. Costs: measured here (2 busy cores, one thread) or as
# studies/README.md and benchmarks/README.md give them.
COSTLY = {
    r"^csph bench(?!.*--(case|from)\b)": "the bench box times its cold start in a fresh process with an empty numba "
                                         "cache: 41 s measured at 2,000 particles and 2 steps (34 s of compilation), "
                                         "more at its 100,000; --suite: five variants and the Table 1 drop, minutes (its measurement "
                                         "runs in this process on a small box: tests/test_cli.py -k bench_measures)",
    r"^python benchmarks/compare_pysph\.py": "installs PySPH into a virtual environment of its own (network, about "
                                             "3 min), then about 2 min",
    r"^python benchmarks/compare_dualsphysics\.py": "171,496 particles, 154 steps on 1 and 2 threads: about 2 min",
    r"^python benchmarks/neighbour_rules_bench\.py": "the Table 1 drop (112,543 particles) and the 150,000-particle "
                                                     "bench box, 6 rounds each: a few minutes",
    r"^python benchmarks/precision_bench\.py": "five variants of the 100,000-particle bench box, 3 rounds: a few "
                                               "minutes",
    r"^python benchmarks/mpi_scaling\.py": "218,648 particles on 1 and 2 ranks, rounds of 30 steps: 5 to 10 min",
    r"^python benchmarks/side_by_side\.py": "checks another commit out (git worktree) and runs the bench on both "
                                            "trees, several rounds: the bench's cost times 2 x rounds",
    r"^python studies/jet_buckling_time_treatment\.py": "about 40 s a run, 3 seeds x 4 time treatments: about 8 min",
    r"^python studies/jet_coiling_time_treatment\.py": "10 to 15 min a run, 3 seeds x 4 time treatments",
    r"^python studies/jet_length_convergence\.py": "the round jet to its impact at 4 to 8 across the nozzle, TSPH "
                                                   "and CSPH: about 1 h 45 min",
    r"^python studies/viscoelastic_step_limit\.py.*--(grid|channel)": "--grid about 40 s, --channel a channel run "
                                                                      "for each multiple: about 1 min for all three",
    r"^python studies/cylinder_vortex\.py": "about 20 min a run, 6 runs: about 2 h",
    r"^python studies/cylinder_channel_profiles\.py": "about 40 min",
}


# --- the plan: what each documented command runs -------------------------------------------------------


@dataclass(frozen=True)
class Lazy:
    """An argument known only when the command runs: the latest checkpoint or snapshot of a run folder, or a
    restart's step limit (`time.max_steps` a few steps beyond the checkpoint it restarts from)."""

    what: str  # "checkpoint", "snapshot" or "restart_cap"
    path: str  # the run folder (or, for restart_cap, the restart's argument)

    def resolve(self, where: Path) -> str:
        folder = where / self.path
        if self.what == "restart_cap":
            chosen = folder if folder.is_file() else _latest(folder / "checkpoints", "checkpoint_*.h5")
            step = int(re.findall(r"\d+", chosen.name)[-1])
            return f"time.max_steps={step + STEPS}"
        if self.what == "checkpoint":
            return str(_latest(folder / "checkpoints", "checkpoint_*.h5").relative_to(where))
        return str(_latest(folder / "snapshots", "snapshot_*.h5").relative_to(where))


def _latest(folder: Path, pattern: str) -> Path:
    found = sorted(folder.glob(pattern))
    if not found:
        raise AssertionError(f"no {pattern} in {folder}")
    return found[-1]


@dataclass
class Step:
    # "cli" (csph in this process), "mpiexec", "script" (in this process), "process", "pytest" (a selection), or
    # "unplanned" (no rule: its test fails)
    kind: str
    argv: tuple  # of str and Lazy
    env: tuple = ()
    ranks: int = 0
    reads: tuple = ()  # run folders it needs, relative to the work folder
    writes: tuple = ()  # folders it makes afresh
    overrides: tuple = ()  # the --set overrides its runs were made with (for a bench --from of them)
    expect: int = 0
    help_only: str = ""  # why only --help runs (COSTLY)
    sources: list = field(default_factory=list)  # (Command, the simple command's text)
    shape: tuple = ()  # under mpiexec: the subcommand and the options the doc gives; one run of each shape
    index: int = 0
    chain: int = 0  # the steps that read what others write share a work folder and an xdist worker

    @property
    def key(self) -> tuple:
        if self.kind == "mpiexec":
            return self.kind, self.shape or self.argv
        return self.kind, self.argv, self.env, self.ranks

    def describe(self) -> str:
        shown = " ".join(a if isinstance(a, str) else f"<{a.what} of {a.path}>" for a in self.argv)
        prefix = {"cli": "csph ", "mpiexec": f"mpiexec -n {self.ranks} csph ", "pytest": "pytest --collect-only ",
              "script": "python "}
        return prefix.get(self.kind, "") + shown

    def where(self) -> str:
        if not self.sources:
            return f"(stands in for a placeholder run folder) {self.describe()}"
        first, text = self.sources[0]
        also = "".join(f"\n  also {c.source}:{c.line}: {t}" for c, t in self.sources[1:])
        return f"{first.source}:{first.line}: {text}\n  ran as: {self.describe()}{also}"


@dataclass
class NotRun:
    command: Command
    text: str
    reason: str
    pattern: str


@dataclass
class Plan:
    steps: list[Step]
    not_run: list[NotRun]
    producers: dict  # (step index, folder) -> the step that writes it for that reader
    commands: int
    simple: int


def _case_name(case: str) -> str | None:
    """The name field of a case the work folder holds from the start (it names the default output folder)."""
    if case in ("mould.yaml", "slot.yaml"):
        return Path(case).stem
    path = ROOT / case
    return yaml.safe_load(path.read_text())["name"] if case.startswith("cases/") and path.is_file() else None


def _coarse(case: str) -> list[str]:
    return COARSE.get(Path(case).stem, []) if case.startswith("cases/") else []


def _path_of(override: str) -> str:
    return override.split("=", 1)[0]


def _merge_overrides(case: str, own: list[str], also_set: set[str] = frozenset()) -> list[str]:
    """The command's overrides with the case's coarse ones: the coarse spacing replaces the command's, the other
    coarse fields apply where the command (or its --vary) does not set them."""
    coarse = [c for c in _coarse(case) if _path_of(c) not in also_set]
    replaced = {_path_of(c) for c in coarse if _path_of(c) == "particles.spacing"}
    kept = [o for o in own if _path_of(o) not in replaced]
    set_here = {_path_of(o) for o in own} | set(also_set)
    return kept + [c for c in coarse if _path_of(c) in replaced or _path_of(c) not in set_here]


def _first_value(vary: str) -> str:
    """A --vary with one value: the largest spacing, otherwise the first value."""
    key, values = vary.split("=", 1)
    items = [v for v in values.split(",") if v.strip()]
    if key == "particles.spacing":
        return f"{key}={max(items, key=float)}"
    return f"{key}={items[0]}"


class Planner:
    """Turns the documented commands into steps, in doc order."""

    def __init__(self):
        self.steps: dict[tuple, Step] = {}
        self.not_run: list[NotRun] = []
        self.last_run: str | None = None  # the folder the current doc's last `csph run` wrote
        self.requests: list[tuple[Step, str, Command]] = []  # a step reads a folder, for a command of a doc

    def add(self, step: Step, command: Command | None, text: str) -> Step:
        known = self.steps.get(step.key)
        if known is None:  # what it reads comes from the writer its first command's doc names
            step.index = len(self.steps)
            self.steps[step.key] = known = step
            for folder in step.reads:
                self.requests.append((known, folder, command))
        if command is not None:
            known.sources.append((command, text))
        return known

    def skip(self, command: Command, text: str, table: dict) -> bool:
        for pattern, reason in table.items():
            if re.search(pattern, text):
                self.not_run.append(NotRun(command, text, reason, pattern))
                return True
        return False

    def plan_command(self, command: Command) -> int:
        # a synopsis line's note after wide spacing: `csph --debug COMMAND ...      (an internal error ...)`
        simple = split_commands(re.sub(r"\s{2,}\(.*$", "", command.text))
        for tokens in simple:
            text = " ".join(t.text for t in tokens)
            if command.exempt:
                self.not_run.append(NotRun(command, text, "the block is marked not checked: syntax only", "marker"))
                continue
            env = []
            while tokens and re.match(r"^[A-Za-z_]\w*=", tokens[0].text):
                env.append(tuple(tokens[0].text.split("=", 1)))
                tokens = tokens[1:]
            text = " ".join(t.text for t in tokens)
            if self.skip(command, text, NOT_RUN):
                continue
            try:
                self.plan_simple(command, text, [t for t in tokens if not t.optional], tuple(env))
            except Exception as e:  # noqa: BLE001 - a command the rules do not read: its test fails, not the collection
                self.add(Step("unplanned", (text, f"{type(e).__name__}: {e}")), command, text)
        return len(simple)

    def plan_simple(self, command: Command, text: str, tokens: list[Token], env: tuple) -> None:
        words = [t.text for t in tokens]
        program = words[0]
        if program == "srun":  # the batch system's launcher: its command runs as it is
            k = 1
            while k < len(words) and words[k].startswith("-"):
                k += 1
            tokens, words, program = tokens[k:], words[k:], words[k]
        if program == "csph":
            self.plan_csph(command, text, tokens[1:], env)
        elif program == "mpiexec":
            ranks, k = 2, 1
            while k < len(words) and words[k].startswith("-"):
                if words[k] in ("-n", "-np") and k + 1 < len(words):
                    ranks = min(int(STAND_IN.get(words[k + 1], words[k + 1])), MAX_RANKS)
                    k += 2
                else:
                    k += 1
            if k == len(words):  # a mention of the launcher: csph starts under it
                self.add(Step("mpiexec", ("--version",), env, ranks, shape=("--version",)), command, text)
            elif words[k] == "csph":
                self.plan_csph(command, text, tokens[k + 1:], env, ranks)
            else:
                self.add(Step("unplanned", (text,)), command, text)
        elif program in ("python", "python3") and words[1:2] == ["-m"] and words[2] == "pytest":
            self.add(Step("pytest", tuple(words[3:]), env), command, text)
        elif program == "pytest":
            self.add(Step("pytest", tuple(words[1:]), env), command, text)
        elif program in ("python", "python3") and words[1:2] == ["-m"] and words[2] == "csph":
            rest = words[3:] or ["--help"]
            self.add(Step("process", ("python", "-m", "csph", *rest), env), command, text)
        elif program in ("python", "python3") and words[1:2] == ["-m"]:
            self.add(Step("process", ("python", "-m", words[2], *(STAND_IN.get(w, w) for w in words[3:])), env),
                     command, text)
        elif program in ("python", "python3") and re.match(r"(studies|benchmarks)/", words[1]):
            self.plan_script(command, text, words[1], words[2:], env)
        else:
            self.add(Step("unplanned", (text,)), command, text)

    def plan_script(self, command: Command, text: str, script: str, args: list[str], env: tuple) -> None:
        for pattern, reason in COSTLY.items():
            if re.search(pattern, text):
                self.not_run.append(NotRun(command, text, reason, pattern))
                self.add(Step("script", (script, *HELP_ARGS.get(script, ["--help"])), env, help_only=reason),
                         command, text)
                return
        reads = []
        out = []
        for a in args:
            if a.split("/")[0] in ("RUN", "RUN_OR_CHECKPOINT"):
                folder = RUN_FOR_SCRIPT.get(script) or self.last_run or "runs/RUN"
                reads.append(folder)
                out.append(folder)
            elif re.fullmatch(r"runs/[\w.-]+", a):  # a run folder a documented `csph run` writes
                # (a script that needs fluid in the snapshots reads its stand-in: STEPS steps of a fill hold none)
                folder = RUN_FOR_SCRIPT.get(script, a)
                reads.append(folder)
                out.append(folder)
            else:
                out.append(STAND_IN.get(a, a))
        extra = list(SCRIPT_ARGS.get(script, []))
        if script in SCRIPT_COARSE:
            extra += SCRIPT_COARSE[script](args)
        writes = ()
        if script == "benchmarks/mid_fill_checkpoints.py":
            names = [out[i + 1] for i, a in enumerate(out) if a == "--case"] or ["two_inlet", "jet_coiling"]
            writes = tuple(f"runs/mid_fill/{n}" for n in names)
        overrides = tuple(extra[i + 1] for i, a in enumerate(extra) if a == "--set")
        self.add(Step("script", (script, *out, *extra), env, reads=tuple(reads), writes=writes,
                      overrides=overrides), command, text)

    def run_folder(self, text: str) -> tuple[str | Lazy, str]:
        """A run folder or checkpoint argument: (what the command gets, the run folder it reads)."""
        text = STAND_IN.get(text, text)
        head, _, tail = text.partition("/")
        if head in ("RUN", "RUN_OR_CHECKPOINT", "CHECKPOINT", "CHECKPOINT_OR_RUN"):
            folder = self.last_run or "runs/RUN"
        elif head == "DIR":
            folder = "runs/DIR"
        else:
            return text, text
        if head == "CHECKPOINT" or re.fullmatch(r"checkpoints/checkpoint_\d+\.h5", tail):
            return Lazy("checkpoint", folder), folder
        if tail.startswith("crash_step_"):
            return Lazy("snapshot", folder), folder
        return (f"{folder}/{tail}" if tail else folder), folder

    def plan_csph(self, command: Command, text: str, tokens: list[Token], env: tuple, ranks: int = 0) -> None:
        kind = "mpiexec" if ranks else "cli"
        call = csph_call(tokens)
        if "--version" in call.global_options:
            self.add(Step(kind, ("--version",), env, ranks), command, text)
            return
        if call.name is None or call.missing_value or len(call.positional) < call.required_arguments():
            # a mention of csph or of a subcommand without its arguments: its help
            argv = tuple(call.global_options) + ((call.name,) if call.name else ()) + ("--help",)
            self.add(Step(kind, argv, env, ranks), command, text)
            return
        name = call.name
        if any(o.flag == "--help" for o in call.options):
            self.add(Step(kind, (name, "--help"), env, ranks), command, text)
            return
        if self.skip(command, text, COSTLY):
            self.add(Step(kind, (name, "--help"), env, ranks, help_only=self.not_run[-1].reason), command, text)
            return
        reads: list[str] = []
        positional: list = []
        case = None
        for t in call.positional:
            if name in ("run", "validate", "preview", "rheometry", "study") and not positional:
                if t.text.split("/")[0] in ("RUN", "DIR"):
                    case, folder = self.run_folder(t.text)
                    reads.append(folder)
                else:
                    case = self.case(t.text, name)
                positional.append(case)
            elif is_placeholder(t.text):
                if not positional and name in ("restart", "info", "plot", "export-vtk", "measure"):
                    value, folder = self.run_folder(t.text)
                    positional.append(value)
                    reads.append(folder)
            else:
                value, folder = self.run_folder(t.text)
                positional.append(value)
                if name in ("restart", "info", "plot", "export-vtk", "measure") and len(positional) == 1:
                    reads.append(folder)
        sets, varies, options = [], [], []
        output = None
        source = None
        for o in call.options:
            value = o.value.text if o.value is not None else None
            if value == "...":  # an option whose value the doc leaves open (`--case ...`): left out
                continue
            if o.name == "set_":
                if not PLACEHOLDER_IN.search(value):
                    sets.append(value)
            elif o.name == "vary":
                if not PLACEHOLDER_IN.search(value):
                    varies.append(value)
            elif o.name == "output":
                output = {"DIR": "runs/DIR", "RUN": "runs/RUN"}.get(value, value)
                if output == "runs/RUN" and self.last_run:
                    output = self.last_run
            elif o.name == "case":
                case = self.case(value, name)
            elif o.name == "source":
                source, folder = self.run_folder(value)
                reads.append(folder)
            elif value is None:
                options.append(o.flag)
            elif not is_placeholder(value) and value != "...":
                options += [o.flag, value]
        argv: list = [name, *positional]
        writes: tuple = ()
        overrides: tuple = ()
        expect = EXPECTED_EXIT.get(text, 0)
        if name == "run":
            sets = _merge_overrides(case, sets) + [f"time.max_steps={STEPS}"]
            if output is not None:
                options += ["--output", output]
            else:
                folder_name = _case_name(case)
                output = f"runs/{folder_name}" if folder_name else None
            if output is not None:
                writes = (output,)
                self.last_run = output
            overrides = tuple(sets)
        elif name == "restart":
            sets.append(Lazy("restart_cap", positional[0] if isinstance(positional[0], str) else reads[0]))
        elif name == "study":
            varies = [_first_value(v) for v in varies]
            sets = _merge_overrides(case, sets, {_path_of(v) for v in varies}) + [f"time.max_steps={STEPS}"]
            writes = (output or f"studies/{_case_name(case)}",)
        elif name == "preview":
            sets = _merge_overrides(case, sets)
            writes = (output or f"runs/{_case_name(case)}/preview",)
        elif name == "rheometry":
            writes = (output or f"runs/{_case_name(case)}-rheometry",)
            options += RHEOMETRY_RATES
        elif name == "bench":
            if source is not None:
                options += ["--from", source]
            if case is not None:
                options += ["--case", case]
                if source is None:
                    sets = _merge_overrides(case, sets)
                else:  # the overrides of the run it restores come with the case (added when the plan is done)
                    sets = sets + [Lazy("producer_overrides", reads[-1])]
            options += BENCH_STEPS
        if output is not None and name != "run":
            options += ["--output", output]
        for s in sets:
            options += ["--set", s]
        for v in varies:
            options += ["--vary", v]
        shape = (name, *sorted({o.flag for o in call.options if not o.optional}))
        step = Step(kind, tuple(argv + options), env, ranks, reads=tuple(dict.fromkeys(reads)), writes=writes,
                    overrides=overrides, expect=expect, shape=shape)
        self.add(step, command, text)

    def case(self, text: str, subcommand: str) -> str:
        if is_placeholder(text) or text in USER_CASES or text == "...":
            return STAND_IN_CASE.get(subcommand, DEFAULT_CASE)
        return text


@cache
def plan() -> Plan:
    planner = Planner()
    commands = simple = 0
    for doc in doc_files():
        planner.last_run = None
        for command in commands_in(doc):
            commands += 1
            simple += planner.plan_command(command)
    steps = list(planner.steps.values())
    # the stand-in runs of placeholder run folders
    for folder, (case, extra) in STAND_IN_RUN.items():
        if any(folder in s.reads for s in steps):
            sets = tuple(_merge_overrides(case, []) + (extra or [f"time.max_steps={STEPS}"]))
            argv = ("run", case, "--output", folder, *[x for s in sets for x in ("--set", s)])
            step = Step("cli", argv, writes=(folder,), overrides=sets, index=len(steps))
            steps.append(step)
    # who writes each folder a step reads: the nearest writer before the reading command in its doc, else the
    # first in its doc, else the first anywhere
    producers: dict = {}
    writers = [(s, c) for s in steps for c, _ in (s.sources or [(None, None)]) for w in s.writes]
    for reader, folder, command in planner.requests:
        candidates = [(s, c) for s, c in writers if folder in s.writes and s is not reader]
        same_doc = [(s, c) for s, c in candidates if c is not None and c.source == command.source]
        before = [(s, c) for s, c in same_doc if c.line <= command.line]
        chosen = (max(before, key=lambda sc: sc[1].line) if before else
                  same_doc[0] if same_doc else candidates[0] if candidates else None)
        if chosen is not None:
            producers.setdefault((reader.index, folder), chosen[0])
    for s in steps:  # a step reads each folder from one producer (its first source's)
        for folder in s.reads:
            if (s.index, folder) not in producers:
                producers[(s.index, folder)] = None
    # chains: steps linked by what they read share a work folder and a worker
    parent = list(range(len(steps)))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for (i, _), producer in producers.items():
        if producer is not None:
            parent[root(i)] = root(producer.index)
    for s in steps:
        s.chain = root(s.index)
    return Plan(steps, planner.not_run, producers, commands, simple)


# --- running ---------------------------------------------------------------------------------------------


class Workspace:
    """A work folder per chain of commands, in each test process; remembers which step wrote each folder."""

    def __init__(self, path: Path):
        self.path = path
        self.owner: dict[str, int] = {}
        self.failed: dict[int, str] = {}
        self.done: set[int] = set()


_WORKSPACES: dict[int, Workspace] = {}


def _tutorial_case() -> str:
    text = (ROOT / "docs" / "tutorial.md").read_text(encoding="utf-8")
    found = re.search(re.escape(MOULD_MARKER) + r".*?-->\s*\n```yaml\n(.*?)\n```", text, re.DOTALL)
    assert found, f"docs/tutorial.md: no yaml block after {MOULD_MARKER!r}"
    return found.group(1) + "\n"


def _slot_case() -> str:
    """The tests' 2D slot inlet over a 1 cm pool (docs/stability.md's slot.yaml)."""
    from tests.helpers import slot_case

    data = slot_case()
    data["fluid_blocks"] = [{"min": [0.0, 0.0], "max": [0.04, 0.01]}]
    return yaml.safe_dump(data)


def _mould_variant(path: Path, name: str, change) -> None:
    """The STL mould's case as `name`.yaml in the work folder, its surface meshes/`name`.stl changed facet by
    facet (the ASCII STL's `facet ... endfacet` blocks) by change(facets) -> facets."""
    case = (ROOT / "cases" / "stl_mould.yaml").read_text(encoding="utf-8")
    assert "meshes/step_mould.stl" in case, ("the open and inverted moulds are made from meshes/step_mould.stl, "
                                             "which cases/stl_mould.yaml does not read")
    surface = (ROOT / "cases" / "meshes" / "step_mould.stl").read_text(encoding="utf-8")
    facets = re.findall(r"facet normal.*?endfacet\n", surface, re.DOTALL)
    (path / "meshes").mkdir(exist_ok=True)
    (path / "meshes" / f"{name}.stl").write_text(f"solid {name}\n{''.join(change(facets))}endsolid {name}\n",
                                                 encoding="utf-8")
    (path / f"{name}.yaml").write_text(case.replace("meshes/step_mould.stl", f"meshes/{name}.stl"), encoding="utf-8")


def _reversed_facet(facet: str) -> str:
    """The facet with its vertex order reversed (and its normal flipped): the triangle's orientation inverted."""
    vertices = re.findall(r"^\s*vertex .*$", facet, re.MULTILINE)
    normal = [-float(x) for x in re.search(r"facet normal (\S+) (\S+) (\S+)", facet).groups()]
    loop = "".join(f"{v}\n" for v in reversed(vertices))
    return f"facet normal {normal[0]} {normal[1]} {normal[2]}\n outer loop\n{loop} endloop\nendfacet\n"


def _melt_case() -> str:
    """docs/howto/model-a-viscoelastic-melt.md's melt.yaml: cases/xpp_melt.yaml with the guide's fluid section."""
    text = (ROOT / "docs" / "howto" / "model-a-viscoelastic-melt.md").read_text(encoding="utf-8")
    found = re.search(r"```yaml\n(fluid:\n.*?)\n```", text, re.DOTALL)
    assert found, "docs/howto/model-a-viscoelastic-melt.md: no yaml block of a fluid section"
    data = yaml.safe_load((ROOT / "cases" / "xpp_melt.yaml").read_text(encoding="utf-8"))
    data["fluid"] = yaml.safe_load(found.group(1))["fluid"]
    return yaml.safe_dump(data, sort_keys=False)


def workspace(chain: int, tmp_path_factory) -> Workspace:
    if chain not in _WORKSPACES:
        path = tmp_path_factory.mktemp(f"doc-commands-{chain}")
        for folder in ("cases", "studies", "benchmarks"):
            shutil.copytree(ROOT / folder, path / folder, ignore=shutil.ignore_patterns("__pycache__"))
        (path / "docs").mkdir()
        shutil.copy(ROOT / "docs" / "case-reference.md", path / "docs")
        (path / "mould.yaml").write_text(_tutorial_case(), encoding="utf-8")
        (path / "slot.yaml").write_text(_slot_case(), encoding="utf-8")
        # docs/howto/import-an-stl-mould.md's broken moulds: one facet deleted, every facet inverted
        _mould_variant(path, "open", lambda facets: facets[1:])
        _mould_variant(path, "inverted", lambda facets: [_reversed_facet(f) for f in facets])
        (path / "melt.yaml").write_text(_melt_case(), encoding="utf-8")
        _WORKSPACES[chain] = Workspace(path)
    return _WORKSPACES[chain]


def _resolve(step: Step, ws: Workspace) -> list[str]:
    out: list[str] = []
    for a in step.argv:
        if isinstance(a, Lazy) and a.what == "producer_overrides":  # `--set <the run's overrides>`
            producer = plan().producers.get((step.index, a.path))
            out.pop()
            for o in producer.overrides if producer is not None else ():
                out += ["--set", o]
        else:
            out.append(a.resolve(ws.path) if isinstance(a, Lazy) else a)
    return out


def _tail(text: str, lines: int = 25) -> str:
    return "\n".join(text.strip().splitlines()[-lines:])


def _run(step: Step, ws: Workspace, monkeypatch) -> tuple[int, str]:
    argv = _resolve(step, ws)
    for folder in step.writes:
        if "--overwrite" not in argv:
            shutil.rmtree(ws.path / folder, ignore_errors=True)
    environment = dict(os.environ, NUMBA_NUM_THREADS="1", PYTHONPATH=os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]))
    environment.update(dict(step.env))
    if step.kind == "cli" and dict(step.env).get("NUMBA_NUM_THREADS", "1") != "1":
        # numba's thread count is fixed when this process starts: a command with more threads is a process
        step = Step("process", ("python", "-m", "csph", *argv), step.env)
        argv = list(step.argv)
    if step.kind == "cli":
        from typer.testing import CliRunner

        import csph.study
        from csph.cli import app

        def variant_here(command, **kwargs):  # a study's variant in this process (its own is tests/test_study.py's)
            assert command[1:3] == ["-m", "csph.study"], command
            csph.study.run_variant(command[3], command[4], command[5:])
            return subprocess.CompletedProcess(command, 0, "", "")

        with monkeypatch.context() as m:
            m.chdir(ws.path)
            m.setenv("CSPH_DEBUG", "0")
            m.setattr(csph.study, "subprocess", SimpleNamespace(run=variant_here))
            result = CliRunner().invoke(app, argv)
        output = result.output
        if result.exception is not None and not isinstance(result.exception, SystemExit):
            import traceback

            output += "".join(traceback.format_exception(result.exception))
        return result.exit_code, output
    if step.kind == "pytest":
        return _selection(step)
    if step.kind == "script":
        return _script(argv, ws, environment["PYTHONPATH"], step.env, monkeypatch)
    if step.kind == "unplanned":
        return 1, (f"no rule to run this command here ({' '.join(step.argv[1:])}): give it one, or add it to "
                   f"NOT_RUN or COSTLY with the reason")
    if step.kind == "mpiexec":
        if MPIEXEC is None:
            pytest.skip("no mpiexec (install the mpi extra: pip install -e '.[mpi,test]')")
        command = [MPIEXEC, "-n", str(step.ranks), sys.executable, "-m", "csph", *argv]
    else:
        command = [sys.executable if a == "python" and k == 0 else a for k, a in enumerate(argv)]
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=TIMEOUT, env=environment,
                              cwd=ws.path, check=False)
    except subprocess.TimeoutExpired as e:
        return -1, f"timed out after {TIMEOUT} s\n{e.stdout or ''}{e.stderr or ''}"
    return done.returncode, done.stdout + done.stderr


def _script(argv: list[str], ws: Workspace, python_path: str, env: tuple, monkeypatch) -> tuple[int, str]:
    """`python SCRIPT ARGS` in this process (runpy, as __main__), in the work folder, on its copy of the script."""
    import contextlib
    import io
    import runpy
    import traceback

    out = io.StringIO()
    with monkeypatch.context() as m:
        m.chdir(ws.path)
        m.setattr(sys, "argv", [str(ws.path / argv[0]), *argv[1:]])
        m.syspath_prepend(str((ws.path / argv[0]).parent))  # as python puts the script's folder first
        m.setenv("PYTHONPATH", python_path)  # for the processes it starts
        for name, value in env:
            m.setenv(name, value)
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
                runpy.run_path(str(ws.path / argv[0]), run_name="__main__")
            code = 0
        except SystemExit as e:
            if isinstance(e.code, str):
                out.write(e.code)
            code = e.code if isinstance(e.code, int) else 0 if e.code is None else 1
        except Exception:  # noqa: BLE001 - the script's failure, with its traceback
            out.write(traceback.format_exc())
            code = 1
    return code, out.getvalue()


def _check_study(step: Step, ws: Workspace) -> str:
    """A study's variants must have finished (a refused or failed variant leaves the study's exit code 0)."""
    if step.kind != "cli" or step.argv[0] != "study" or not step.writes:
        return ""
    results = [json.loads(p.read_text()) for p in sorted((ws.path / step.writes[0]).glob("variants/*/result.json"))]
    bad = [r for r in results if r.get("status") != "finished"]
    if not results or bad:
        return f"the study's variants did not finish: {bad or 'none ran'}"
    return ""


def _shown_message(step: Step, output: str) -> str:
    """A refusal a console block shows must be the one csph gives: the shown message's first line, without its
    `file:line:column: ` location and with `...` standing for any text, in the output (spaces compared loosely)."""
    for command, _ in step.sources:
        shown = command.shown.splitlines()[0] if command.shown else ""
        shown = re.sub(r"^\S+:\d+:\d+: ", "", shown)
        if not shown:
            continue
        wanted = ".*?".join(re.escape(" ".join(piece.split())) for piece in shown.split("..."))
        if not re.search(wanted, " ".join(output.split())):
            return f"its message is not the one {command.source}:{command.line} shows:\n  {shown}"
    return ""


def ensure(step: Step, ws: Workspace, monkeypatch) -> None:
    """Run what the step reads (unless the workspace holds that writer's output), then the step itself."""
    for folder in step.reads:
        producer = plan().producers.get((step.index, folder))
        if producer is None:
            raise AssertionError(f"{step.where()}\n  reads {folder}, which no documented command writes")
        if ws.owner.get(folder) != producer.index or not (ws.path / folder).exists():
            if producer.index in ws.failed:
                raise AssertionError(f"{step.where()}\n  reads {folder}, which this command writes and which failed:"
                                     f"\n  {producer.where()}\n{ws.failed[producer.index]}")
            ensure(producer, ws, monkeypatch)
    code, output = _run(step, ws, monkeypatch)
    problem = "" if code == step.expect else f"exit code {code} (expected {step.expect})"
    if not problem and step.expect != 0:
        problem = _shown_message(step, output)
    if not problem and step.expect == 0:
        problem = _check_study(step, ws)
    if problem:
        ws.failed[step.index] = f"{problem}; the output ends:\n{_tail(output)}"
        for folder in step.writes:
            ws.owner.pop(folder, None)
        raise AssertionError(f"{step.where()}\n  {problem}; the output ends:\n{_tail(output)}")
    ws.done.add(step.index)
    for folder in step.writes:
        ws.owner[folder] = step.index


# --- the pytest command lines: one collection, every selection ----------------------------------------------


@cache
def _selections() -> dict:
    steps = [s for s in plan().steps if s.kind == "pytest"]
    out = Path(os.environ.get("TMPDIR", "/tmp")) / f"csph-doc-selections-{os.getpid()}.json"
    env = dict(os.environ, CSPH_DOC_SELECTIONS=json.dumps([list(s.argv) for s in steps]),
               CSPH_DOC_SELECTIONS_OUT=str(out), PYTHONPATH=os.pathsep.join(
                   [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]))
    env.pop("PYTEST_XDIST_WORKER", None)
    env.pop("PYTEST_ADDOPTS", None)
    done = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-n", "0", "-m", "", "-p",
                           "tests.doc_selections_plugin", "-p", "no:cacheprovider", "tests"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=TIMEOUT, check=False)
    assert out.is_file(), f"the collection of the tests failed:\n{_tail(done.stdout + done.stderr)}"
    results = json.loads(out.read_text())
    out.unlink()
    return {s.argv: r for s, r in zip(steps, results)}


def _selection(step: Step) -> tuple[int, str]:
    result = _selections()[step.argv]
    if "error" in result:
        return 4, result["error"]
    if not result["selected"]:
        return 5, f"selects no test (-k {result['keyword']!r}, -m {result['markexpr']!r})"
    return 0, f"{result['selected']} tests, first {result['first']}"


# --- the tests -----------------------------------------------------------------------------------------------


def _params():
    seen: dict[str, int] = {}
    params = []
    for step in plan().steps:
        if not step.sources:
            continue
        command, _ = step.sources[0]
        name = f"{command.source}:{command.line}"
        seen[name] = seen.get(name, 0) + 1
        name += f"#{seen[name]}" if seen[name] > 1 else ""
        # the pytest selections share one collection of the tests
        marks = [pytest.mark.xdist_group("doc-commands-pytest" if step.kind == "pytest" else
                                         f"doc-commands-{step.chain}")]
        if step.kind == "mpiexec":
            marks.append(pytest.mark.mpi)
        params.append(pytest.param(step.index, id=name, marks=marks))
    return params


# about 2.5 min on one core with a warm kernel cache
@pytest.mark.parametrize("index", _params())
def test_the_documented_command_runs(index, tmp_path_factory, monkeypatch):
    step = plan().steps[index]
    ws = workspace(step.chain, tmp_path_factory)
    if index in ws.failed:  # it ran before this test, for a command that reads what it writes
        raise AssertionError(f"{step.where()}\n  {ws.failed[index]}")
    if index not in ws.done:
        ensure(step, ws, monkeypatch)


def test_every_documented_command_runs_or_is_listed_with_its_reason():
    """Nothing is left out silently: each command runs, or NOT_RUN or COSTLY says why; each of their patterns
    matches a documented command. Prints the tally (pytest -s)."""
    p = plan()
    used = {n.pattern for n in p.not_run}
    unused = [pattern for pattern in [*NOT_RUN, *COSTLY] if pattern not in used]
    assert not unused, f"patterns of NOT_RUN or COSTLY that match no documented command: {unused}"
    run = [s for s in p.steps if s.sources and not s.help_only]
    helps = [s for s in run if s.argv[-1:] == ("--help",)]
    print(f"\n{p.commands} documented commands, {p.simple} simple commands; {len(run)} distinct runs "
          f"({len(helps)} of them --help of a mention), by kind:")
    for kind in ("cli", "mpiexec", "script", "process", "pytest", "unplanned"):
        print(f"  {kind}: {sum(1 for s in run if s.kind == kind)}")
    print(f"--help only (COSTLY): {sum(1 for s in p.steps if s.help_only)} distinct")
    print("not run:")
    reasons: dict[str, list[NotRun]] = {}
    for n in p.not_run:
        reasons.setdefault(n.reason, []).append(n)
    for reason, items in reasons.items():
        print(f"  {len(items)} x {reason}")
        for n in items:
            print(f"      {n.command.source}:{n.command.line}: {n.text}")
    assert len(run) > 50


DOC = """\
```sh
csph run cases/jet_coiling.yaml --set particles.spacing=1e-3 --set scheme.viscous_form=morris [--set time.end=T]
csph restart runs/jet_coiling --set time.end=0.45
csph info RUN
csph study cases/taylor_green.yaml --vary particles.spacing=0.04,0.02 --vary scheme.gradient=tsph,csph --set time.end=0.5
csph validate
pip install -e .
NUMBA_NUM_THREADS=1 python studies/jet_buckling_time_treatment.py
pytest -k nothing
mpiexec -n 4 csph run CASE
```
"""


def test_the_planner_makes_each_command_cheap_and_chains_what_reads_a_run():
    from tests.doc_commands import commands_in_text

    planner = Planner()
    for command in commands_in_text(DOC, "doc.md"):
        planner.plan_command(command)
    run, restart, info, study, validate, script, selection, mpi = planner.steps.values()
    sets = [run.argv[k + 1] for k, a in enumerate(run.argv) if a == "--set"]
    assert run.argv[:2] == ("run", "cases/jet_coiling.yaml") and run.writes == ("runs/jet_coiling",)
    # the coarse spacing replaces the command's, the coarse geometry comes too, the optional part does not
    assert sets == ["scheme.viscous_form=morris", *COARSE["jet_coiling"], f"time.max_steps={STEPS}"]
    assert restart.reads == ("runs/jet_coiling",) and restart.argv[-1] == Lazy("restart_cap", "runs/jet_coiling")
    assert info.argv == ("info", "runs/jet_coiling")  # RUN: the doc's last run
    assert "--vary" in study.argv and "particles.spacing=0.04" in study.argv and "scheme.gradient=tsph" in study.argv
    assert "particles.spacing=0.05" not in study.argv  # the vary's spacing, not the coarse one
    assert validate.argv == ("validate", "--help")  # a mention
    assert script.argv == ("studies/jet_buckling_time_treatment.py", "--help") and script.help_only
    assert script.env == (("NUMBA_NUM_THREADS", "1"),)
    assert selection.kind == "pytest" and selection.argv == ("-k", "nothing")
    assert mpi.kind == "mpiexec" and mpi.ranks == MAX_RANKS and mpi.argv[:2] == ("run", DEFAULT_CASE)
    assert [(n.text, n.pattern) for n in planner.not_run] == [
        ("pip install -e .", r"^pip install\b"),
        ("python studies/jet_buckling_time_treatment.py", r"^python studies/jet_buckling_time_treatment\.py")]


def test_a_shown_refusal_must_be_the_message_csph_gives():
    from tests.doc_commands import commands_in_text

    doc = ("```console\n$ csph validate open.yaml\nopen.yaml:17:23: walls.0.file: the surface in '.../meshes/open.stl' "
           "is not closed (3 edges belong to one triangle only, ...)\n```\n")
    command = commands_in_text(doc, "doc.md")[0]
    assert command.shown.startswith("open.yaml:17:23: walls.0.file")
    step = Step("cli", ("validate", "open.yaml"), expect=2, sources=[(command, command.text)])
    given = ("open.yaml:9:5: walls.0.file: the surface in\n'/tmp/x/meshes/open.stl' is not closed (3 edges belong to "
             "one triangle only, 0 to more than two)")
    assert _shown_message(step, given) == ""  # another location, another path for the ..., wrapped: the same
    assert "is not the one doc.md:2 shows" in _shown_message(step, given.replace("3 edges", "2 edges"))
