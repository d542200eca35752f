"""The package layering: a module imports only from its own package or from a lower layer, and no two
packages import each other, directly or through others. Both module-level imports and imports inside
functions count: a function-level import is still a dependency, only a later one.

Layers, lowest first (docs/method.md, "Package layout"):

| layer | units | what they hold |
| --- | --- | --- |
| 0 | `csph` (`__init__`), `csph.errors` | the version and the error types |
| 1 | `csph.physics` | point-wise laws (kernels, EOS, stress rates) |
| 2 | `csph.sph` | particle kinds, neighbour search and the pair loops |
| 3 | `csph.case` | the case schema, loading, checks and every derived number |
| 4 | `csph.scene` | a case's initial particles |
| 5 | `csph.parallel` | the communicators and the domain decomposition |
| 6 | `csph.io` | snapshots, checkpoints, diagnostics, VTK export |
| 7 | `csph.analysis` | measures of a state or of a run's files, the `csph info` report |
| 8 | `csph.engine` | the state, the integrator, the run loop and its output hooks |
| 9 | `csph.estimate`, `csph.rheometry` | the run-time estimate; homogeneous-flow rheometry |
| 10 | `csph.bench`, `csph.case_bench`, `csph.study` | measured runs |
| 11 | `csph.cli` | the command line |
| 12 | `csph.__main__` | `python -m csph` |
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import csph

PACKAGE = Path(csph.__file__).parent

LAYERS = {
    "csph": 0,
    "csph.errors": 0,
    "csph.physics": 1,
    "csph.sph": 2,
    "csph.case": 3,
    "csph.scene": 4,
    "csph.parallel": 5,
    "csph.io": 6,
    "csph.analysis": 7,
    "csph.engine": 8,
    "csph.estimate": 9,
    "csph.rheometry": 9,
    "csph.bench": 10,
    "csph.case_bench": 10,
    "csph.study": 10,
    "csph.cli": 11,
    "csph.__main__": 12,
}


def _module_name(path: Path) -> str:
    parts = ("csph",) + path.relative_to(PACKAGE).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_module(name: str) -> bool:
    if not name.startswith("csph."):
        return False
    path = PACKAGE.joinpath(*name.split(".")[1:])
    return path.is_dir() or path.with_suffix(".py").is_file()


def _unit(module: str) -> str:
    """The layering unit of a module: its subpackage (csph.sph.kinds -> csph.sph), or the module itself
    for the top-level modules."""
    parts = module.split(".")
    if len(parts) >= 2 and (PACKAGE / parts[1]).is_dir():
        return ".".join(parts[:2])
    return module if module in LAYERS else "csph"


def _imports(path: Path) -> list[tuple[str, int]]:
    """(imported csph module, line) of every import in the file, at any depth."""
    module = _module_name(path)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                names = [".".join(base + ([node.module] if node.module else []))]
            else:
                names = [node.module or ""]
            # `from csph.sph import passes` names a module, not an attribute of the package's __init__
            names = [f"{names[0]}.{a.name}" if _is_module(f"{names[0]}.{a.name}") else names[0] for a in node.names]
        else:
            continue
        found += [(name, node.lineno) for name in names if name == "csph" or name.startswith("csph.")]
    return found


def _edges() -> list[tuple[str, str, str]]:
    """(importing unit, imported unit, where) of every import across units."""
    edges = []
    for path in sorted(PACKAGE.rglob("*.py")):
        unit = _unit(_module_name(path))
        for name, line in _imports(path):
            target = _unit(name)
            if target != unit:
                edges.append((unit, target, f"{path.relative_to(PACKAGE.parent)}:{line} imports {name}"))
    return edges


def test_every_module_has_a_layer():
    units = {_unit(_module_name(p)) for p in PACKAGE.rglob("*.py")}
    assert units <= set(LAYERS), f"not in LAYERS: {sorted(units - set(LAYERS))}"


def test_no_module_imports_a_higher_layer():
    upward = [where for unit, target, where in _edges() if LAYERS[target] > LAYERS[unit]]
    assert not upward, "imports of a higher layer:\n" + "\n".join(upward)


def test_no_import_cycle_between_packages():
    graph: dict[str, set[str]] = {}
    for unit, target, _ in _edges():
        graph.setdefault(unit, set()).add(target)
    cycles = []
    state: dict[str, int] = {}  # 1 on the current path, 2 done

    def visit(unit: str, path: list[str]) -> None:
        state[unit] = 1
        for target in sorted(graph.get(unit, ())):
            if state.get(target) == 1:
                cycles.append(" -> ".join(path[path.index(target):] + [target]))
            elif target not in state:
                visit(target, path + [target])
        state[unit] = 2

    for unit in sorted(graph):
        if unit not in state:
            visit(unit, [unit])
    assert not cycles, "import cycles between packages:\n" + "\n".join(cycles)


def test_same_layer_units_do_not_import_each_other():
    same = [where for unit, target, where in _edges() if LAYERS[target] == LAYERS[unit]
            and not {unit, target} <= {"csph", "csph.errors"}]
    assert not same, "imports within a layer, between units:\n" + "\n".join(same)


def test_case_derived_numbers_need_no_numba():
    """csph.case (the schema, the checks and the derived numbers) imports without numba."""
    code = "import sys, csph.case, csph.case.derived, csph.case.checks; print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_validate_does_not_import_numba():
    """`csph validate` checks a case, builds its scene to count the particles and estimates the run, all
    without numba: a user waits for no compiler to learn whether a case is valid."""
    case = Path(__file__).parent.parent / "cases" / "two_inlet.yaml"
    code = (
        "import sys\n"
        "from typer.testing import CliRunner\n"
        "from csph.cli import app\n"
        f"result = CliRunner().invoke(app, ['validate', {str(case)!r}])\n"
        "assert result.exit_code == 0, result.output\n"
        "assert 'valid' in result.output\n"
        "print('numba' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr + out.stdout
    assert out.stdout.strip().splitlines()[-1] == "False"


def _mpi_uses(path: Path) -> list[str]:
    """Where a module outside csph.parallel imports mpi4py, asks a communicator whether it is parallel
    (`comm.parallel`) or reaches through it to the MPI communicator (`comm.comm.*`, `comm.MPI`)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        where = f"{path.relative_to(PACKAGE.parent)}:{getattr(node, 'lineno', 0)}"
        if isinstance(node, ast.Import) and any(a.name.split(".")[0] == "mpi4py" for a in node.names):
            found.append(f"{where} imports mpi4py")
        elif isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "mpi4py":
            found.append(f"{where} imports mpi4py")
        elif isinstance(node, ast.Attribute) and node.attr in ("parallel", "comm", "MPI"):
            # comm.parallel, x.comm.y, comm.MPI: the communicator's own name, seen from outside it
            inner = node.value
            name = inner.attr if isinstance(inner, ast.Attribute) else getattr(inner, "id", "")
            if name == "comm":
                found.append(f"{where} uses {name}.{node.attr}")
    return found


def test_only_the_parallel_package_knows_about_mpi():
    """The serial communicator answers every call the engine and io make, so no module outside
    csph.parallel asks whether the run is parallel, touches the MPI communicator or imports mpi4py."""
    uses = [use for path in sorted(PACKAGE.rglob("*.py")) if "parallel" not in path.relative_to(PACKAGE).parts[:1]
            for use in _mpi_uses(path)]
    assert not uses, "MPI outside csph.parallel:\n" + "\n".join(uses)


def test_the_engine_takes_its_measures_from_the_caller():
    """The run loop's case-specific measures (the fill measures) are handed in by its caller: no engine
    module imports csph.analysis."""
    found = [where for unit, target, where in _edges() if unit == "csph.engine" and target == "csph.analysis"]
    assert not found, "\n".join(found)


def test_the_serial_communicator_answers_every_call_of_the_mpi_one():
    """Each public method of the MPI communicator and of its step plan has its serial counterpart, so code
    outside csph.parallel never needs to ask which one it holds."""
    from csph.parallel.mpi import MpiCommunicator
    from csph.parallel.serial import SerialCommunicator
    from csph.parallel.step_plan import LocalStepPlan, MpiStepPlan

    def methods(cls):
        return {name for name in dir(cls) if not name.startswith("_") and callable(getattr(cls, name))}

    assert methods(MpiCommunicator) <= methods(SerialCommunicator), methods(MpiCommunicator) - methods(SerialCommunicator)
    # plan_step is the MPI plan's own arithmetic, called from its before_step
    assert methods(MpiStepPlan) - {"plan_step"} <= methods(LocalStepPlan)
