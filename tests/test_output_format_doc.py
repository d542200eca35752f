"""docs/output-format.md against the files of real runs, in both directions: every dataset, attribute, column and
file the document names is written by a run that should have it, and every one the files hold is documented.

The names are read from the document's tables (the first backticked cell of each row), its folder tree, its
code blocks and the sentences that say when a name is written. Six runs of two steps cover the conditions: a
polymer model, inlets, mirror and moving walls, 3D, implicit viscosity, the extrapolated midpoint, the
log-conformation form and single precision. Each is a case and overrides that tests/test_cases.py or
tests/test_checkpoint.py already runs, so that the kernels they compile are compiled there too.
"""

from __future__ import annotations

import ast
import json
import re
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from csph import __version__
from csph.case.checks import holds_fluid_volume
from csph.case.loader import load_case
from csph.cli import app
from csph.io.diagnostics import read_diagnostics
from csph.io.output import MARKER
from tests.coarse_cases import COARSE
from tests.helpers import dump, slot_case

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "output-format.md"
TEXT = DOC.read_text(encoding="utf-8")
STEPS = 2

# the XPP channel at 10 across, as tests/test_checkpoint.py runs it
CHANNEL = ["particles.spacing=1e-4", "domain.max=[1.2e-3, 1.0e-3]", "fluid_blocks.0.max=[1.2e-3, 1.0e-3]",
           "scheme.particle_shifting.form=fickian"]
RUNS = {
    # 2D XPP, two inlets, the corrected gradient, delta-SPH, shifting (tests/test_cases.py)
    "two_inlet_2d": ("two_inlet_2d.yaml", COARSE["two_inlet_2d"]),
    # mirror walls, a moving wall (tests/test_cases.py)
    "couette_moving_wall": ("couette_moving_wall.yaml", COARSE["couette_moving_wall"]),
    # 3D, an inlet, implicit viscosity, the extrapolated midpoint (tests/test_cases.py)
    "jet_coiling_melt": ("jet_coiling_melt.yaml", COARSE["jet_coiling_melt"]),
    # the log-conformation form; the direct form with the extrapolated midpoint (tests/test_checkpoint.py)
    "xpp_log_conformation": ("poiseuille_xpp.yaml", CHANNEL + ["scheme.polymer_stress_form=log_conformation",
                                                               "time.integrator=predictor_corrector"]),
    "xpp_extrapolated": ("poiseuille_xpp.yaml", CHANNEL + ["scheme.polymer_stress_form=direct",
                                                           "time.integrator=extrapolated_midpoint"]),
    # the slot inlet in single precision (tests/test_checkpoint.py); its case file is written below
    "slot_float32": (None, []),
}
EXPORTED = "two_inlet_2d"  # the run csph export-vtk exports: polymer stress, walls and reservoirs

runner = CliRunner()


def invoke(*args):
    result = runner.invoke(app, [str(a) for a in args])
    assert result.exit_code == 0 and result.exception is None, (args, result.output, result.exception)
    return result


# ---------------------------------------------------------------------------------------------
# reading the document


def section(heading: str) -> str:
    """The text under the line `heading` (e.g. "## run.log") up to the next heading of its level or above,
    headings inside fenced code left aside."""
    level = len(heading.split()[0])
    lines = TEXT.splitlines()
    assert heading in lines, f"docs/output-format.md lost its heading {heading!r}"
    start = lines.index(heading) + 1
    fenced = False
    for k in range(start, len(lines)):
        fenced ^= lines[k].startswith("```")
        if not fenced and re.match(rf"#{{1,{level}}} ", lines[k]):
            return "\n".join(lines[start:k])
    return "\n".join(lines[start:])


def tables(text: str) -> list[tuple[list[str], list[list[str]]]]:
    """Every markdown table of `text`: (its header's cells, its rows' cells); `\\|` inside a cell is no
    cell boundary."""
    found, block = [], []
    for line in text.splitlines() + [""]:
        if line.startswith("|"):
            block.append([c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))])
            continue
        if len(block) >= 2:
            found.append((block[0], block[2:]))
        block = []
    return found


def table(text: str, *header: str) -> list[list[str]]:
    """The rows of the one table of `text` whose header begins with `header`."""
    rows = [rows for head, rows in tables(text) if head[: len(header)] == list(header)]
    assert len(rows) == 1, f"docs/output-format.md: {len(rows)} tables with the header {header}"
    return rows[0]


def ticked(text: str) -> list[str]:
    """The backticked names of `text`, in order."""
    return re.findall(r"`([^`]+)`", text)


def words(text: str) -> list[str]:
    """'the velocity, pressure, mass and polymer stress' -> ['velocity', 'pressure', 'mass', 'polymer_stress']"""
    text = re.sub(r"^the\s+", "", " ".join(text.split()))
    return [w.replace(" ", "_") for w in re.split(r",\s*|\s+and\s+", text) if w]


def as_regex(example: str) -> str:
    """A file name of the document as a pattern: each run of digits any digits of that length."""
    return re.sub(r"\d+", lambda m: rf"\d{{{len(m.group())}}}", re.escape(example))


SNAPSHOTS = section("## Snapshots")
VISCOELASTIC = section("## Viscoelastic runs")
DIAGNOSTICS = section("## diagnostics.csv")
CHECKPOINTS = section("### Checkpoints, restart and crash snapshots")
RUN_LOG = section("## run.log")
FOLDER = section("## The run folder")
EXPORT = section("## Export to ParaView")


def documented_file_attributes() -> dict[str, str]:
    """{attribute: type} of a snapshot file."""
    return {ticked(row[0])[0]: row[1] for row in table(SNAPSHOTS, "attribute", "type")}


def documented_datasets() -> dict[str, tuple[str, str, str]]:
    """{name: (dtype, shape, unit)} of /particles, from the datasets table."""
    out = {}
    for row in table(SNAPSHOTS, "dataset"):
        path, unit = ticked(row[0])[0], ticked(row[3])[0]
        assert path.startswith("/particles/"), path
        out[path.removeprefix("/particles/")] = (row[1], row[2], unit)
    return out


def documented_polymer_dataset() -> tuple[str, set[str], dict[int, int], str]:
    """(name, the fluid models whose snapshots hold it, {dimension: components}, unit) from "Viscoelastic runs"."""
    found = re.search(r"run with (.*?) also hold `/particles/(\w+)`\s*\[(.*?)\].*?3D \((.*?)\), 2D \((.*?)\)",
                      VISCOELASTIC, re.S)
    assert found, "docs/output-format.md, Viscoelastic runs: the sentence naming the polymer stress dataset changed"
    models = ticked(found.group(1))
    assert models[0].startswith("fluid.model: "), models
    models[0] = models[0].removeprefix("fluid.model: ")
    return (found.group(2), set(models), {3: len(found.group(4).split(",")), 2: len(found.group(5).split(","))},
            found.group(3))


def documented_float32() -> tuple[set[str], set[str]]:
    """The snapshot datasets that are float32 with scheme.precision: float32, and those that stay float64."""
    found = re.search(r"`scheme\.precision: float32`\s+the\s+(.+?)\s+are\s+float32.*?while\s+(.+?)\s+stay\s+float64",
                      SNAPSHOTS, re.S)
    assert found, "docs/output-format.md, Snapshots: the sentence on float32 fields changed"
    known = set(documented_datasets()) | {documented_polymer_dataset()[0]}

    def names(text):
        out = {w if w in known else w.removesuffix("s") for w in words(text)}
        assert out <= known, (out - known, "not snapshot datasets")
        return out

    return names(found.group(1)), names(found.group(2))


def documented_columns() -> tuple[list[str], list[str], list[tuple[str, str]], list[str]]:
    """diagnostics.csv: (the columns of every run, the per-inlet ones with {k}, (column, its `when`) of the
    conditional ones, the header line shown)."""
    always, per_inlet, conditional = [], [], []
    for head, rows in tables(DIAGNOSTICS):
        if head[0] != "column":
            continue
        for row in rows:
            name = ticked(row[0])[0]
            if head[1] == "when":
                conditional.append((name, row[1]))
            elif "{k}" in name:
                per_inlet.append(name)
            else:
                always.append(name)
            if head[1] == "unit":  # the header's bracket holds the unit column's unit; none for "-"
                unit = re.sub(r"\s*[(\[].*", "", row[1])  # "m^3 (2D: m^2)" -> "m^3", "m [inlet]" -> "m"
                assert name.endswith(f" [{unit}]") if unit != "-" else "[" not in name, (name, row[1])
    shown = re.search(r"```\n(step,[^\n]*)\n```", DIAGNOSTICS)
    assert shown, "docs/output-format.md lost the diagnostics header line"
    return always, per_inlet, conditional, shown.group(1).split(",")


def holds(when: str, case) -> bool:
    """Whether a condition of the document, `path.to.field: value`, holds for `case`."""
    (condition,) = ticked(when)
    path, value = condition.split(": ")
    actual = case
    for part in path.split("."):
        actual = getattr(actual, part)
    return str(actual) == value


def documented_checkpoint_attributes() -> dict[str, tuple[str, str]]:
    """{attribute: (type, meaning)} of a checkpoint."""
    out = {}
    for row in table(CHECKPOINTS, "attribute", "type"):
        names, types = ticked(row[0]), [t.strip() for t in row[1].split(",")]
        assert len(types) in (1, len(names)), row
        for name, kind in zip(names, types * len(names) if len(types) == 1 else types):
            out[name] = (kind, row[2])
    return out


# what the document's "with ..." phrases of the integrator's measures mean
INTEGRATOR_CONDITIONS = {
    "the extrapolated midpoint": lambda case: case.time.integrator == "extrapolated_midpoint",
    "implicit viscosity": lambda case: case.time.viscosity == "implicit",
    "a held fluid volume": holds_fluid_volume,
}


def documented_integrator_keys(case) -> set[str]:
    """The keys of a checkpoint's `integrator` JSON for `case`."""
    meaning = documented_checkpoint_attributes()["integrator"][1]
    inner = meaning[meaning.index("(") + 1: meaning.rindex(")")]
    first, *more = inner.split(";")
    keys = set(ticked(first))
    for part in more:
        found = re.match(r"\s*with (.+?) also (.*)", part)
        assert found and found.group(1) in INTEGRATOR_CONDITIONS, (part, "a condition this test does not know")
        if INTEGRATOR_CONDITIONS[found.group(1)](case):
            keys |= set(ticked(found.group(2)))
    return keys


def documented_inflow_keys() -> tuple[set[str], str, set[str]]:
    """(the keys of the `inflow` JSON, the key of the list of inlet states, the keys of each state)."""
    meaning = documented_checkpoint_attributes()["inflow"][1]
    found = re.search(r"a list under `(\w+)` \((.*?)\) and `(\w+)`", meaning)
    assert found, meaning
    return {found.group(1), found.group(3)}, found.group(1), set(ticked(found.group(2)))


def documented_checkpoint_datasets() -> tuple[set[str], set[str], set[str]]:
    """(every /state name, those every run has, the other datasets' paths)."""
    found = re.search(r"\*\*Datasets:\*\*(.*?)\n\n", CHECKPOINTS, re.S)
    assert found, "docs/output-format.md lost the checkpoint datasets paragraph"
    paragraph = found.group(1)
    names = {n for n in ticked(paragraph) if re.fullmatch(r"\w+", n)}
    always = {n for n in ticked(paragraph.split(";")[0]) if re.fullmatch(r"\w+", n)}
    paths = {n.lstrip("/") for n in ticked(paragraph) if n.startswith("/") and n != "/state/NAME"}
    assert "/state/NAME" in ticked(paragraph)
    return names, always, paths


def documented_folder() -> tuple[dict[str, str], dict[str, list[str]]]:
    """The run folder's tree: ({top-level entry: what it is}, {folder: [example file names]})."""
    found = re.search(r"```\n(DIR/\n.*?)```", FOLDER, re.S)
    assert found, "docs/output-format.md lost the run folder's tree"
    top, inner, parent = {}, {}, None
    for line in found.group(1).splitlines()[1:]:
        name, _, about = line.strip().partition(" ")
        if name == "...":
            continue
        if len(line) - len(line.lstrip()) == 2:
            top[name], parent = about.strip(), name
        else:
            inner.setdefault(parent, []).append(name)
    return top, inner


# ---------------------------------------------------------------------------------------------
# the runs


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, tuple[Path, object]]:
    """{name: (run folder, the case as run)}, each run STEPS steps; the EXPORTED one exported to vtp."""
    tmp = tmp_path_factory.mktemp("output_format")
    slot = slot_case()
    slot["scheme"] = {"precision": "float32"}
    (tmp / "slot.yaml").write_text(dump(slot))
    out = {}
    for name, (case_file, overrides) in RUNS.items():
        path = ROOT / "cases" / case_file if case_file else tmp / "slot.yaml"
        folder = tmp / name
        sets = [a for o in overrides + [f"time.max_steps={STEPS}"] for a in ("--set", o)]
        invoke("run", path, *sets, "--output", folder, "--no-progress")
        out[name] = folder, load_case(folder / "case.yaml").case
    invoke("export-vtk", out[EXPORTED][0])
    return out


def test_the_runs_meet_every_condition(runs):
    """Between them the runs hold what each conditional name needs (so the checks below see every name)."""
    cases = [case for _, case in runs.values()]
    polymer_models = documented_polymer_dataset()[1]
    assert any(c.fluid.model in polymer_models for c in cases) and any(c.fluid.model == "newtonian" for c in cases)
    assert any(len(c.inlets) > 1 for c in cases) and any(not c.inlets for c in cases)
    assert {c.dimension for c in cases} == {2, 3}
    assert any(c.scheme.precision == "float32" for c in cases)
    for _, when in documented_columns()[2]:
        assert any(holds(when, c) for c in cases) and not all(holds(when, c) for c in cases), when
    for condition in INTEGRATOR_CONDITIONS.values():
        assert any(condition(c) for c in cases) and not all(condition(c) for c in cases)


def snapshot_files(folder: Path) -> list[Path]:
    files = sorted((folder / "snapshots").glob("*.h5"))
    assert len(files) == 2, files  # t = 0 and the last step
    return files


@pytest.mark.parametrize("name", RUNS)
def test_snapshot_datasets_and_attributes_are_the_documented_ones(runs, name):
    folder, case = runs[name]
    datasets = documented_datasets()
    polymer, models, components, polymer_unit = documented_polymer_dataset()
    single, double = documented_float32()
    is_polymer = case.fluid.model in models
    for path in snapshot_files(folder):
        with h5py.File(path, "r") as f:
            kinds = {"float64": np.floating, "int64": np.integer, "string": str}
            attributes = documented_file_attributes()
            assert set(f.attrs) == set(attributes), path
            for attribute, kind in attributes.items():
                assert isinstance(f.attrs[attribute], kinds[kind]), (attribute, f.attrs[attribute])
            assert f.attrs["dimension"] == case.dimension and f.attrs["csph_version"] == __version__
            assert list(f) == ["particles"]
            g = f["particles"]
            assert set(g) == set(datasets) | ({polymer} if is_polymer else set()), (name, sorted(g))
            n, dim = len(g["id"]), case.dimension
            for dataset, (dtype, shape, unit) in datasets.items():
                ds = g[dataset]
                want = dtype
                if case.scheme.precision == "float32" and dataset in single:
                    want = "float32"
                assert ds.dtype == np.dtype(want), (name, dataset, ds.dtype)
                assert ds.shape == ast.literal_eval(shape.replace("N", str(n)).replace("D", str(dim))), dataset
                assert ds.attrs["unit"] == unit and ds.attrs["description"], dataset
            if is_polymer:
                ds = g[polymer]
                assert ds.shape == (n, len(case.fluid.modes), components[dim]), ds.shape
                assert ds.attrs["unit"] == polymer_unit and ds.attrs["description"]
                assert ds.dtype == (np.float32 if case.scheme.precision == "float32" else np.float64)
    assert double <= set(datasets) and not single & double


@pytest.mark.parametrize("name", RUNS)
def test_diagnostics_columns_are_the_documented_ones(runs, name):
    folder, case = runs[name]
    always, per_inlet, conditional, shown = documented_columns()
    assert shown == always  # the header line shown is the table's columns, in order
    want = always + [c.format(k=k) for k in range(len(case.inlets)) for c in per_inlet]
    want += [column for column, when in conditional if holds(when, case)]
    header = (folder / "diagnostics.csv").read_text().splitlines()[0].split(",")
    assert header == want, name
    d = read_diagnostics(folder / "diagnostics.csv")
    assert d["step"][-1] == STEPS and all(np.isfinite(d[c.split(" [")[0]]).all() for c in want if "fill" not in c)


def datasets_of(f, holding_data: bool = False) -> list[str]:
    """The paths of the datasets of the open HDF5 file `f` (only those whose data takes space: `holding_data`)."""
    found = []
    f.visititems(lambda n, item: found.append(n) if isinstance(item, h5py.Dataset)
                 and (item.id.get_storage_size() or not holding_data) else None)
    return found


@pytest.mark.parametrize("name", RUNS)
def test_checkpoint_attributes_and_header_are_the_documented_ones(runs, name):
    folder, case = runs[name]
    (path,) = sorted((folder / "checkpoints").glob("*.h5"))
    attributes = documented_checkpoint_attributes()
    with h5py.File(path, "r") as f:
        want = {a for a, (_, meaning) in attributes.items() if case.inlets or "with inlets only" not in meaning}
        assert set(f.attrs) == want, name
        kinds = {"float64": np.floating, "int64": np.integer, "string": str}
        for attribute, (kind, _) in attributes.items():
            if attribute in f.attrs:
                assert isinstance(f.attrs[attribute], kinds[kind]), (attribute, f.attrs[attribute])
        assert set(json.loads(f.attrs["integrator"])) == documented_integrator_keys(case), name
        if case.inlets:
            keys, states, state_keys = documented_inflow_keys()
            inflow = json.loads(f.attrs["inflow"])
            assert set(inflow) == keys and len(inflow[states]) == len(case.inlets)
            assert all(set(s) == state_keys for s in inflow[states])
        userblock = f.userblock_size
        with_data = datasets_of(f, holding_data=True)
    # the checksum header: one line of each documented kind, a dataset line per dataset that holds data
    lines = path.read_bytes()[:userblock].rstrip(b"\0").decode("ascii").splitlines()
    documented = [ticked(row[0])[0] for row in table(CHECKPOINTS, "line", "meaning")]
    assert lines[0] == documented[0].replace("VERSION", __version__)
    forms = {d.split()[0]: len(d.split()) for d in documented[1:]}
    assert {line.split()[0] for line in lines[1:]} == set(forms)
    assert all(len(line.split()) == forms[line.split()[0]] for line in lines[1:]), lines
    assert sorted(line.split()[-1] for line in lines if line.startswith("dataset ")) == sorted(with_data)


def test_checkpoint_datasets_are_the_documented_ones(runs):
    """Every /state array a checkpoint holds is named in the document, and every one it names is written by one
    of the runs; each holds a row per particle or none."""
    names, always, paths = documented_checkpoint_datasets()
    written = set()
    for name, (folder, _) in runs.items():
        (path,) = sorted((folder / "checkpoints").glob("*.h5"))
        with h5py.File(path, "r") as f:
            found = datasets_of(f)
            state = {n.removeprefix("state/") for n in found if n.startswith("state/")}
            assert set(found) - {f"state/{n}" for n in state} == paths, name  # serial: the neighbour list
            assert state <= names, (name, sorted(state - names), "undocumented")
            assert always <= state, (name, sorted(always - state))
            n = f.attrs["n_owned"]
            assert len(f["state/id"]) == n
            for s in state:
                assert f[f"state/{s}"].shape[0] in (0, n), (name, s, f[f"state/{s}"].shape)
            written |= state
    assert written == names, (sorted(names - written), "documented but written by none of the runs")


@pytest.mark.parametrize("name", RUNS)
def test_run_folder_holds_the_documented_files(runs, name):
    folder, _ = runs[name]
    top, inner = documented_folder()
    entries = [p.name + ("/" if p.is_dir() else "") for p in folder.iterdir()]
    for entry in entries:
        assert any(re.fullmatch(as_regex(t), entry) for t in top), (entry, "not in the documented tree")
    for entry, about in top.items():
        if not about.startswith("only"):
            assert entry in entries, entry
    for sub, examples in inner.items():
        for p in (folder / sub).iterdir():
            assert any(re.fullmatch(as_regex(e), p.name) for e in examples), (sub, p.name)
    assert MARKER in top
    marker = json.loads((folder / MARKER).read_text())
    assert marker["written_by"] == "csph run" and marker["csph_version"] == __version__


def template(text: str) -> str:
    """A line of the document with placeholders as a pattern: `...` any word (at the end, the rest of the line),
    STEPS and N a count, DIR a path."""
    rest = text.endswith(" ...")
    pattern = re.escape(text.removesuffix(" ...")).replace(r"\.\.\.", r"\S+") + (" .*" if rest else "")
    return re.sub(r"\b(STEPS|N)\b", r"\\d+", pattern).replace("DIR", ".+")


@pytest.mark.parametrize("name", RUNS)
def test_run_log_lines_are_the_documented_ones(runs, name):
    folder, case = runs[name]
    lines = (folder / "run.log").read_text().splitlines()
    layout = ticked(RUN_LOG)[0]  # `YYYY-MM-DD HH:MM:SS,mmm LEVEL message`
    levels = ticked(re.search(r"LEVEL being (.*?):", RUN_LOG).group(1))
    tokens = {"YYYY": r"\d{4}", "MM": r"\d\d", "DD": r"\d\d", "HH": r"\d\d", "SS": r"\d\d", "mmm": r"\d{3}",
              "LEVEL": f"({'|'.join(levels)})", "message": "(.+)"}
    line = re.compile(re.sub("|".join(tokens), lambda m: tokens[m.group()], layout))
    messages = []
    for text in lines:
        found = line.fullmatch(text)
        assert found, text
        if found.group(1) != "WARNING":  # the scene builder's notes
            messages.append(found.group(2))
    # each documented kind of line, as a pattern of the message; every line of the log is one of them
    assert "- the csph version, the case name and the case file;" in RUN_LOG
    assert "- particle counts by kind and the set-up time" in RUN_LOG
    kinds = {"start": rf"csph {re.escape(__version__)}, case {case.name} from \S+",
             "counts": r"particles: \{.*\}; set-up and compilation \S+ s"}
    for kind in re.findall(r"^- one line per (\w+) written: file name, step and time;$", RUN_LOG, re.M):
        kinds[kind] = rf"{kind} ({kind}_\d+\.h5): step \d+, t = \S+ s"
        files = {p.name for p in (folder / f"{kind}s").glob("*.h5")}
        logged = [re.fullmatch(kinds[kind], m).group(1) for m in messages if re.fullmatch(kinds[kind], m)]
        assert sorted(logged) == sorted(files) and files, kind
    (stopped,) = [t for t in ticked(RUN_LOG) if t.startswith("stopped by")]
    kinds["stopped"] = template(stopped)
    (finished,) = [t for t in ticked(RUN_LOG) if t.startswith("finished:")]
    kinds["finished"] = template(finished)
    found = [next((k for k, pattern in kinds.items() if re.fullmatch(pattern, m)), m) for m in messages]
    assert set(found) == set(kinds), found
    assert found[0] == "start" and found[-1] == "finished" and found.count("stopped") == 1, found


def test_vtk_export_holds_the_documented_blocks_files_and_fields(runs):
    folder, _ = runs[EXPORTED]
    blocks = ticked(re.search(r"\*\*Blocks\*\*:(.*?)\(", EXPORT, re.S).group(1))
    fields = ticked(re.search(r"\*\*Fields\*\*:(.*?)`--fields", EXPORT, re.S).group(1))
    time_fields = ticked(re.search(r"\*\*Time\*\*:(.*?)\n- ", EXPORT, re.S).group(1))
    row = next(r for r in table(EXPORT, "format", "files") if ticked(r[0]) == ["vtp"])
    patterns = [re.escape(t).replace("BLOCK", f"({'|'.join(blocks)})").replace("NNNNNN", r"(\d{6})")
                .replace("RUN", re.escape(folder.name)) for t in ticked(row[1])]
    files = sorted((folder / "vtk" / "vtp").iterdir())
    written = {}
    for p in files:
        if p.name == MARKER:
            continue
        found = [m for m in (re.fullmatch(pattern, p.name) for pattern in patterns) if m]
        assert found, (p.name, "not a documented file name")
        if found[0].groups():
            written.setdefault(int(found[0].group(2)), set()).add(found[0].group(1))
    single_mode = {f for f in fields if not re.search(r"_mode\d+$", f)}
    assert re.search(r"The fluid block\s+is always written", EXPORT)
    for index, path in enumerate(snapshot_files(folder)):
        with h5py.File(path, "r") as f:
            kind = f["particles/kind"][...]
        present = {"fluid"} | {b for b, k in zip(blocks, (0, 1, 2)) if np.any(kind == k)}
        assert written[index] == present, (index, written[index], present)
        for block in present:
            header = (folder / "vtk" / "vtp" / f"{block}_{path.stem}.vtp").read_bytes().split(b"<AppendedData")[0]
            point_data = re.search(rb"<PointData[^>]*>(.*?)</PointData>", header).group(1)
            assert set(re.findall(rb'Name="(\w+)"', point_data)) == {f.encode() for f in single_mode}, block
            field_data = re.search(rb"<FieldData>(.*?)</FieldData>", header).group(1)
            names = {n.decode() for n in re.findall(rb'Name="(\w+)"', field_data)}
            assert names == {"TimeValue"} and names <= set(time_fields)
