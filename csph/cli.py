"""The `csph` command line: a thin typer layer over the packages, no physics here.

User errors (`csph.errors.CsphError`) end as their message on stderr and the
error's exit code (2 for a bad case), never as a traceback.
"""

from __future__ import annotations

import functools
import json
import math
import os
import sys
import time
import traceback
from pathlib import Path
from typing import Annotated, Optional

import numpy as np
import typer

from csph import __version__
from csph.errors import CaseError, CsphError, InternalError

ABORT_GRACE_SECONDS = 1.0  # [s] a failing rank waits before it aborts the job, so that its message is forwarded

app = typer.Typer(
    name="csph",
    help="Corrected SPH simulator of Newtonian and viscoelastic free-surface flows.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)

SetOption = Annotated[
    Optional[list[str]],
    typer.Option(
        "--set",
        metavar="PATH=VALUE",
        help="Override a case value, e.g. --set time.end=0.5 or --set walls.0.open=[+z]; repeatable. "
        "VALUE is read as YAML.",
        show_default=False,
    ),
]
ProgressOption = Annotated[
    bool, typer.Option("--progress/--no-progress", help="Show a progress bar (plain lines when not a terminal).")
]
MaxWallTimeOption = Annotated[
    Optional[float], typer.Option("--max-wall-time", min=0, help="Stop with a checkpoint after this many seconds of "
                                  "wall clock (before a batch system's limit); resume with csph restart.",
                                  show_default=False)
]
OverwriteOption = Annotated[
    bool, typer.Option("--overwrite", help="Replace the output folder if csph wrote it (it holds csph's marker "
                       "csph-folder.json and nothing csph does not write there) and the case file is not in it.")
]
CaseArgument = Annotated[Path, typer.Argument(metavar="CASE", help="The case file (YAML).", show_default=False)]


def _err(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def debugging() -> bool:
    """Whether an internal error prints its traceback: `csph --debug ...` or CSPH_DEBUG set (not 0)."""
    return os.environ.get("CSPH_DEBUG", "0") not in ("", "0")


def internal_error(error: BaseException) -> InternalError:
    """An InternalError for an exception no check anticipated (one a run's loop has described already is
    passed on as it is)."""
    if isinstance(error, InternalError):
        return error
    where = ""
    frames = traceback.extract_tb(error.__traceback__)
    if frames:
        where = f" (in {Path(frames[-1].filename).name}, line {frames[-1].lineno})"
    return InternalError(
        f"csph: internal error: {type(error).__name__}: {error}{where}. This is a fault in csph, not in the case: "
        f"please report it with the case file and the command. Run with csph --debug ... (or CSPH_DEBUG=1) to "
        f"see the traceback.")


def _user_errors(func):
    """Turn CsphError into its message on stderr and its exit code; anything else is an internal error
    (exit 4), its traceback shown only when debugging()."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            return func(*args, **kwargs)
        except CsphError as e:
            if isinstance(e, InternalError) and debugging():
                _err("".join(traceback.format_exception(e.__cause__ or e)))
            _exit_with(e)
        except KeyboardInterrupt:
            _err("csph: interrupted")
            raise typer.Exit(130) from None
        except OSError as e:  # a file the command needed could not be read or written
            where = f" ({e.filename})" if getattr(e, "filename", None) else ""
            _exit_with(CsphError(f"csph: {e.strerror or e}{where}; check that the path exists, is writable and "
                                 f"has free space. Files written before are kept."))
        except typer.Exit:
            raise
        except Exception as e:  # a fault in csph: one paragraph, the traceback only when asked for
            if debugging():
                _err(traceback.format_exc())
            _exit_with(internal_error(e))

    return wrapper


def _exit_with(error: CsphError) -> None:
    """Print the error and exit with its code (under mpiexec, as _parallel_exit)."""
    rank, size = _ranks()
    if size > 1:
        _parallel_exit(error, rank)
    _err(str(error))
    raise typer.Exit(error.exit_code) from None


def _ranks() -> tuple[int, int]:
    from csph.parallel.launch import launched_ranks

    return launched_ranks()


def _parallel_exit(error: CsphError, rank: int) -> None:
    """Under mpiexec: an error all ranks share is printed once and every rank exits with its code; one
    rank's own error is printed by that rank and aborts the job, so that no other rank waits for ever."""
    if error.collective:
        if rank == 0:
            _err(str(error))
        raise typer.Exit(error.exit_code)
    _err(f"rank {rank}: {error}")
    # the launcher forwards a rank's output through a pipe and drops what it has not read yet when the job
    # is aborted: a moment's wait lets the message reach the user's terminal
    time.sleep(ABORT_GRACE_SECONDS)
    from csph.parallel.launch import abort_job

    abort_job(error.exit_code)
    raise typer.Exit(error.exit_code)


def _version(value: bool) -> None:
    if value:
        print(f"csph {__version__}")
        raise typer.Exit(0)


@app.callback()
def _main(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version and exit.")
    ] = False,
    debug: Annotated[
        bool, typer.Option("--debug", help="On an internal error (exit code 4), print the traceback too "
                           "(as CSPH_DEBUG=1 does).")
    ] = False,
) -> None:
    """Corrected SPH simulator of Newtonian and viscoelastic free-surface flows."""
    if debug:
        os.environ["CSPH_DEBUG"] = "1"


def _load_checked(case: Path, sets: Optional[list[str]]):
    """Load and check a case; raise CaseError with every error; return (loaded, warnings)."""
    from csph.case.checks import check_case
    from csph.case.loader import load_case

    loaded = load_case(case, tuple(sets or ()))
    errors, warnings = check_case(loaded)
    if errors:
        raise CaseError(errors)
    return loaded, warnings


def _human_bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} GiB"


def _particle_counts(case) -> tuple[dict[str, int], list[str]]:
    """Counts by kind from the scene builder, and its notes."""
    from csph.case.derived import counts_by_kind

    from csph.scene.build import build_scene

    scene = build_scene(case)
    return counts_by_kind(scene.kind), list(getattr(scene, "notes", []) or [])


def _s(x: float) -> str:
    return f"{x:.4g}"


def _run_time_rows(row, case, steps: int, particles: float) -> None:
    """The expected run time and what it rests on."""
    from csph.estimate import COLD_START_SECONDS, WARM_START_SECONDS, estimate_run_time, human_seconds, rate_text

    estimate = estimate_run_time(case, steps, particles)
    rate = rate_text(estimate.rate)
    row("run time", f"about {human_seconds(estimate.seconds)} of stepping ({steps:,} steps x {particles:,.0f} "
        f"particles at {rate} particle-steps/s), plus set-up and compilation: {COLD_START_SECONDS[0]} to "
        f"{COLD_START_SECONDS[1]} s on a first run, {WARM_START_SECONDS[0]} to {WARM_START_SECONDS[1]} s after")
    accuracy = ("an estimate, within about a factor of 2 while the machine is as busy as it was for the bench"
                if estimate.measured else "most idle machines run faster, a busy one slower")
    row("run time from", f"{estimate.basis}; {accuracy}")


@app.command()
@_user_errors
def validate(case: CaseArgument, set_: SetOption = None) -> None:
    """Check a case and print its summary; exit 2 with every problem if it is not valid."""
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    from csph.case.derived import bytes_per_particle, derive

    loaded, warnings = _load_checked(case, set_)
    c = loaded.case
    d = derive(c)
    try:
        counts, notes = _particle_counts(c)
    except CaseError as e:
        raise CaseError(loaded.locate(e.messages)) from None

    table = Table(title=Text(f"csph case {c.name}"), show_header=False, box=None, padding=(0, 2))
    table.add_column("what", style="bold", no_wrap=True)
    table.add_column("value")

    def row(label: str, value: str) -> None:
        table.add_row(Text(label), Text(value))

    row("case", c.name + (f": {c.description}" if c.description else ""))
    row("source", str(loaded.source))
    if loaded.overrides:
        row("overrides", " ".join(f"--set {o}" for o in loaded.overrides))
    row("dimension", f"{c.dimension}D")
    total = sum(counts.values())
    row("particles", ", ".join(f"{k.replace('_', ' ')} {v:,}" for k, v in counts.items()) + f"; total {total:,}")
    mean_particles = float(total)  # over the run, for its time: inflow adds to it below
    if c.inlets:
        from csph.case.derived import inlet_volume

        injected = sum(inlet_volume(i, c.dimension, c.time.end) for i in c.inlets) / d.d0**c.dimension
        fluid_now = counts["fluid"]
        row("inflow", f"about {injected:,.0f} fluid particles injected by t = {_s(c.time.end)} s: "
            f"about {fluid_now + injected:,.0f} fluid at the end")
        total += int(injected)
        mean_particles += 0.5 * injected  # an inlet's rate is steady: half of it, on average over the run
    moving = [(i, w.motion) for i, w in enumerate(c.walls) if getattr(w, "motion", None) is not None]
    if moving:
        row("moving walls", "; ".join(
            f"walls.{i}: {_s(sum(v * v for v in m.velocity) ** 0.5)} m/s from {_s(m.start)} s"
            + (f" to {_s(m.end)} s" if m.end is not None else "") for i, m in moving))
    f = c.fluid
    from csph.physics.models import model_of

    row("fluid", model_of(f).summary(f, _s))
    sch = c.scheme
    shifting = sch.particle_shifting.form
    if shifting != "none":
        from csph.case.checks import shifting_detects_surfaces

        shifting += (" (free-surface particles left alone)" if shifting_detects_surfaces(c)
                     else " (every fluid particle, voids included)")
    row("scheme", f"gradient {sch.gradient}, viscosity {sch.viscous_form}, diffusion {sch.density_diffusion.form}, "
        f"artificial viscosity {_s(sch.artificial_viscosity.coefficient)}, shifting {shifting}")
    row("spacing d0", f"{_s(d.d0)} m")
    row("smoothing h", f"{_s(d.h)} m (h/d0 = {_s(c.particles.smoothing_ratio)}), support 2h = {_s(d.support_radius)} m")
    limits = ", ".join(
        f"{name} {_s(value)} s" + (" (binding)" if name == d.dt_binding else "") for name, value in d.limits.items()
    )
    if d.implicit_viscosity and math.isfinite(d.dt_viscous):
        limits += f"; viscous {_s(d.dt_viscous)} s removed by the implicit solve (time.viscosity: implicit)"
    row("dt limits", limits)
    if d.dt_fixed:
        row("time step", f"fixed {_s(d.dt)} s")
    else:
        row("time step", f"adaptive, first about {_s(d.dt)} s (max speed taken as U)")
    if c.time.integrator == "extrapolated_midpoint":
        from csph.case.derived import elastic_limit, extrapolated_midpoint_cost

        ratio = extrapolated_midpoint_cost(d.limits, elastic_limit(c.fluid, c.time.viscous_factor, d.h,
                                                                   "predictor_corrector", d.implicit_viscosity))
        damped = "relaxation limit is" if d.implicit_viscosity else "viscous and relaxation limits are"
        row("integrator", f"extrapolated midpoint: one evaluation a step; its {damped} a "
            f"third of the predictor-corrector's; with the limits above it needs {ratio:.2g} times the "
            "predictor-corrector's evaluations (below 1: cheaper)")
    else:
        row("integrator", "predictor-corrector: two evaluations a step")
    steps = f"{d.estimated_steps:,}"
    if c.time.max_steps is not None and d.estimated_steps >= c.time.max_steps:
        steps += " (time.max_steps)"
    row("steps", f"about {steps} to t = {_s(c.time.end)} s")
    _run_time_rows(row, c, d.estimated_steps, mean_particles)
    row("reference", f"U = {_s(d.reference_velocity)} m/s ({d.reference_velocity_source}); "
        f"L = {_s(d.reference_length)} m ({d.reference_length_source})")
    row("Reynolds", f"Re = U L / nu = {d.reynolds:.4g}")
    row("Mach", f"Ma = U / c = {d.mach:.3g}")
    if d.weissenberg is not None:
        row("Weissenberg", f"Wi = lambda0b U / L = {d.weissenberg:.3g} (longest mode)")
    bpp = bytes_per_particle(c)
    row("memory", f"about {_human_bytes(total * bpp)} ({bpp} B per particle)")

    console = Console(highlight=False, soft_wrap=False)
    console.print(table)
    for w in warnings:
        print(f"warning: {w}")
    for n in notes:
        print(f"note: {n}")
    print(f"{loaded.source}: valid" + (f", {len(warnings)} warning(s)" if warnings else ""))


@app.command()
@_user_errors
def schema() -> None:
    """Print the JSON schema of case files (for editor completion of YAML)."""
    from csph.case.schema import json_schema

    print(json.dumps(json_schema(), indent=2))


@app.command()
@_user_errors
def run(
    case: CaseArgument,
    set_: SetOption = None,
    output: Annotated[
        Optional[Path],
        typer.Option("--output", "-o", help="Output folder [default: runs/<case name>].", show_default=False),
    ] = None,
    overwrite: OverwriteOption = False,
    progress: ProgressOption = True,
    max_wall_time: MaxWallTimeOption = None,
) -> None:
    """Run a case. Nothing is written when the case has errors. SIGTERM or Ctrl-C finishes the step, writes a
    checkpoint and stops (exit 0; resume with csph restart); SIGUSR1 writes a checkpoint and goes on."""
    from csph.parallel.launch import communicator

    comm = communicator()  # an MpiCommunicator when this is one of several MPI ranks
    loaded, warnings = _load_checked(case, set_)
    if comm.rank == 0:
        for w in warnings:
            _err(f"warning: {w}")
    from csph.analysis.fill import FillMeasures
    from csph.engine.run import run_case

    run_case(loaded, output_dir=output, overwrite=overwrite, progress=progress, warnings=warnings,
             max_wall_time=max_wall_time, comm=comm, measures=FillMeasures)


@app.command()
@_user_errors
def restart(
    run_dir: Annotated[Path, typer.Argument(metavar="CHECKPOINT_OR_RUN", help="A run folder (its latest checkpoint) "
                                            "or a checkpoint file.", show_default=False)],
    set_: SetOption = None,
    progress: ProgressOption = True,
    max_wall_time: MaxWallTimeOption = None,
) -> None:
    """Continue a run from a checkpoint, into the same run folder. Only the end time, time.max_steps, the
    output intervals, the guard's thresholds, the step's safety factors and an inlet's perturbation may
    change (--set time.end=2); with only the first three changed, the continued run is the same run, bit
    for bit."""
    from csph.analysis.fill import FillMeasures
    from csph.engine.run import restart_run
    from csph.parallel.launch import communicator

    restart_run(run_dir, tuple(set_ or ()), progress=progress, max_wall_time=max_wall_time, comm=communicator(),
                measures=FillMeasures)


@app.command()
@_user_errors
def plot(
    run_dir: Annotated[Path, typer.Argument(metavar="RUN", help="A run's output folder.", show_default=False)],
    field: Annotated[str, typer.Option("--field", help="Colour of the fluid: u, v, w (3D), speed, pressure, "
                                                       "density, or a polymer stress tau_<xx|yy|xy|...>[_<mode>], "
                                                       "modes from 0.")] = "speed",
    every: Annotated[int, typer.Option("--every", min=1, help="Picture every Nth snapshot.")] = 1,
    slice_axis: Annotated[Optional[str], typer.Option("--slice", help="Axis normal to the slice: x, y or z "
                                                                      "[default: y in 3D].")] = None,
) -> None:
    """Write PNGs of a run into RUN/plots: the diagnostics against time, and each snapshot's particles
    coloured by a field (a 3D view and a slice in 3D). No display needed."""
    from csph.io.diagnostics import read_diagnostics
    from csph.io.pictures import (FieldError, diagnostics_pictures, field_values, parse_field, particle_pictures,
                                   snapshot_layout)
    from csph.io.snapshots import read_snapshot

    diag_file = run_dir / "diagnostics.csv"
    if not diag_file.is_file():
        raise CsphError(f"{run_dir}: not a csph run folder (no diagnostics.csv); give the folder `csph run` wrote")
    axis = None
    if slice_axis is not None:
        if slice_axis not in ("x", "y", "z"):
            raise CsphError(f"--slice: expected x, y or z (got {slice_axis!r})")
        axis = "xyz".index(slice_axis)
    from csph.case.loader import load_case

    case = load_case(run_dir / "case.yaml").case
    spacing = case.particles.spacing
    snapshots = sorted((run_dir / "snapshots").glob("snapshot_*.h5"))[::every]
    # the field is checked against the run (its first snapshot, else its case) before anything is written
    if snapshots:
        layout = snapshot_layout(read_snapshot(snapshots[0]))
    else:
        layout = (case.dimension, len(case.fluid.modes or ()) if case.fluid.model != "newtonian" else 0)
    try:
        parse_field(field, *layout)
    except FieldError as e:
        raise CsphError(f"--field: {e}") from None
    out = run_dir / "plots"
    out.mkdir(exist_ok=True)
    written = [diagnostics_pictures(read_diagnostics(diag_file), out / "diagnostics.png")]
    for path in snapshots:
        snap = read_snapshot(path)
        try:
            field_values(snap, field)
        except FieldError as e:
            raise CsphError(f"--field: {path.name}: {e}") from None
        written += particle_pictures(snap, field, out / path.stem, f"{path.stem}, t = {snap['time']:.4g} s, "
                                     f"{field}", spacing, slice_axis=axis)
    print(f"wrote {len(written)} pictures into {out}")


@app.command("export-vtk")
@_user_errors
def export_vtk_command(
    source: Annotated[Path, typer.Argument(metavar="RUN", help="A run's output folder, or one snapshot file "
                                           "(e.g. a crash snapshot).", show_default=False)],
    every: Annotated[int, typer.Option("--every", min=1, help="Every Nth snapshot (the last always).")] = 1,
    fields: Annotated[Optional[str], typer.Option("--fields", help="Comma-separated fields [default: all], "
                                                  "e.g. velocity,pressure.", show_default=False)] = None,
    fmt: Annotated[str, typer.Option("--format", help="vtp (.pvd of PolyData, any ParaView), vtu (.pvd of "
                                     "UnstructuredGrid, via meshio) or vtkhdf (one temporal file per block, "
                                     "ParaView 5.12+).")] = "vtp",
    output: Annotated[Optional[Path], typer.Option("--output", "-o", help="Folder for the export "
                                                   "[default: RUN/vtk]; it gets a sub-folder per format.",
                                                   show_default=False)] = None,
    float64: Annotated[bool, typer.Option("--float64", help="Write float64 instead of float32.")] = False,
) -> None:
    """Write a run's snapshots as a ParaView time series, with fluid, walls and inlet reservoirs as separate
    blocks; field names and SI units as in the snapshots (docs/output-format.md)."""
    from csph.io.vtk_export import export_vtk

    chosen = [f.strip() for f in fields.split(",") if f.strip()] if fields else None
    path, count = export_vtk(source, output, every, chosen, fmt, float64)
    print(f"wrote {count} snapshot(s) as {fmt} into {path.parent}; open {path} in ParaView")


@app.command()
@_user_errors
def info(
    source: Annotated[Path, typer.Argument(metavar="RUN", help="A run's output folder, or one checkpoint file.",
                                           show_default=False)],
    tail: Annotated[int, typer.Option("--tail", min=0, help="How many diagnostics rows to show.")] = 5,
) -> None:
    """What a run folder holds: the case, progress and how the run ended, snapshots, every checkpoint and
    whether its checksums hold, the last diagnostics rows, and how to resume."""
    from csph.analysis.run_info import run_report

    print(run_report(source, tail))


@app.command()
@_user_errors
def measure(
    run_dir: Annotated[Path, typer.Argument(metavar="RUN", help="A run's output folder.", show_default=False)],
) -> None:
    """Print the fill measures of a run's snapshots, one line per snapshot: time, fluid particles, lost
    particles, fill fraction and per inlet the jet length, the contact point's excursion, the jet's bend
    and the front's distance (diagnostics.csv's fill columns, taken at the snapshot times;
    docs/output-format.md). Lost particles are those a snapshot holds behind a wall."""
    from csph.analysis.fill import snapshot_fill_measures

    names, rows = snapshot_fill_measures(run_dir)
    print(" ".join(["time", "n_fluid", *names]))
    for row in rows:
        print(f"{row['time']:.4g} {row['n_fluid']} " + " ".join(f"{row[n]:.4g}" for n in names))


@app.command()
@_user_errors
def study(
    case: CaseArgument,
    vary: Annotated[Optional[list[str]], typer.Option("--vary", metavar="KEY=V1,V2,...",
                    help="A field and its values, e.g. particles.spacing=5e-5,2.5e-5 or scheme.gradient=tsph,csph; "
                         "repeatable: every combination runs.", show_default=False)] = None,
    set_: SetOption = None,
    output: Annotated[Optional[Path], typer.Option("--output", "-o", help="Study folder [default: "
                      "studies/<case name>].", show_default=False)] = None,
) -> None:
    """Run the variants of a case and measure each one's error against the case's reference (start-up
    Poiseuille, Oldroyd-B Poiseuille, Taylor-Green, the elliptical drops, the dam break, spin-down, the cylinder
    array, the Oldroyd-B cylinder channel) and its cost;
    write study.csv, study.md and study.png with the Pareto front. A finished variant is not run again."""
    from csph.study import parse_vary, run_study

    out = run_study(case, parse_vary(vary), tuple(set_ or ()), output, progress=lambda text: _err(text))
    print(f"wrote {out / 'study.csv'}, {out / 'study.md'} and {out / 'study.png'}")


@app.command()
@_user_errors
def preview(
    case: CaseArgument,
    set_: SetOption = None,
    output: Annotated[Optional[Path], typer.Option("--output", "-o", help="Folder for the files "
                                                   "[default: runs/<case name>/preview].", show_default=False)] = None,
) -> None:
    """Write the case's initial particles (fluid, walls, inlet reservoirs) as PNGs and as preview.vtu for
    ParaView, to check the mould before a long run."""
    from csph.io.output import claim_folder
    from csph.io.pictures import particle_pictures, write_preview_vtu
    from csph.scene.build import build_scene

    loaded, warnings = _load_checked(case, set_)
    for w in warnings:
        _err(f"warning: {w}")
    c = loaded.case
    scene = build_scene(c)
    out = output if output is not None else Path("runs") / c.name / "preview"
    claim_folder(out, "preview", "preview")
    snap = {"position": scene.position, "velocity": scene.velocity, "kind": scene.kind,
            "pressure": np.zeros(len(scene.kind)), "density": scene.density}
    written = particle_pictures(snap, "speed", out / "preview", f"{c.name}: initial particles", c.particles.spacing)
    written.append(write_preview_vtu(out / "preview.vtu", scene))
    counts = ", ".join(f"{k} {v:,}" for k, v in scene.counts.items())
    print(f"{counts}; wrote " + ", ".join(str(p) for p in written))


def _parse_rates(text: str) -> tuple[float, float, int]:
    try:
        lo, hi, n = text.split(":")
        lo, hi, n = float(lo), float(hi), int(n)
    except ValueError:
        lo, hi, n = 0.0, 0.0, 0
    if not (0 < lo < hi and n >= 2):
        raise CsphError(f"--rates: expected MIN:MAX:COUNT with 0 < MIN < MAX [1/s] and COUNT >= 2, like 0.1:1000:17 "
                        f"(got {text!r})")
    return lo, hi, n


@app.command()
@_user_errors
def rheometry(
    case: CaseArgument,
    set_: SetOption = None,
    output: Annotated[
        Optional[Path],
        typer.Option("--output", "-o", help="Output folder [default: runs/<case name>-rheometry].", show_default=False),
    ] = None,
    rates: Annotated[
        Optional[str],
        typer.Option("--rates", help="Rates of the steady sweeps, MIN:MAX:COUNT in 1/s, log-spaced "
                                     "[default: 0.01 to 100 per longest relaxation time, 17 rates].",
                     show_default=False),
    ] = None,
    overwrite: OverwriteOption = False,
) -> None:
    """Drive the case's fluid model through homogeneous shear and extension (a virtual rheometer).

    Writes steady sweeps (eta, Psi1, Psi2, eta_E, eta_P) and start-up curves as CSV and PNG, from the
    same stress-rate code the simulations run."""
    import numpy as np

    from csph.io.output import check_output_dir, prepare_output_dir

    loaded, warnings = _load_checked(case, set_)
    for w in warnings:
        _err(f"warning: {w}")
    c = loaded.case
    if c.fluid.model == "newtonian":
        from csph.physics.models import MODEL_CODES

        raise CsphError(f"{loaded.source}: fluid.model is newtonian; rheometry needs a viscoelastic model "
                        f"({', '.join(MODEL_CODES)}) with its modes.")
    sweep_rates = None
    if rates is not None:
        lo, hi, n = _parse_rates(rates)
        sweep_rates = np.logspace(np.log10(lo), np.log10(hi), n)
    out = Path(output) if output is not None else Path("runs") / f"{c.name}-rheometry"
    keep = (Path(loaded.source),)
    check_output_dir(out, overwrite, kind="rheometry", keep=keep)
    from csph.rheometry import run_rheometry

    out = prepare_output_dir(out, overwrite, subfolders=(), kind="rheometry", keep=keep)
    (out / "case.yaml").write_text(loaded.resolved_yaml())
    result = run_rheometry(c, out, sweep_rates)
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"{c.name}: {c.fluid.model}, steady material functions")
    for col in ("rate 1/s", "eta Pa s", "Psi1 Pa s^2", "Psi2 Pa s^2", "eta_E Pa s", "eta_P Pa s"):
        table.add_column(col, justify="right")
    for sh, un, pl in zip(result["shear"], result["uniaxial"], result["planar"]):
        table.add_row(f"{sh['rate']:.3g}", f"{sh['eta']:.4g}", f"{sh['psi1']:.4g}", f"{sh['psi2']:.4g}",
                      f"{un['eta_E']:.4g}", f"{pl['eta_P']:.4g}")
    Console().print(table)
    print(f"rheometry written to {out} (steady_*.csv, startup_*.csv, steady.png, startup.png)")


def _parse_threads(text: str) -> list[int]:
    try:
        values = [int(t) for t in text.replace(" ", "").split(",") if t]
    except ValueError:
        values = []
    if not values or any(v < 1 for v in values):
        raise CsphError(f"--threads: expected a comma-separated list of thread counts like 1,2 (got {text!r})")
    return values


BOX_DEFAULTS = {"model": "newtonian", "gradient": "tsph", "precision": "float64", "viscous_form": "morris",
                "integrator": "predictor_corrector"}


def _positive_steps(steps: Optional[int]) -> None:
    if steps is not None and steps < 1:
        raise CsphError(f"--steps: expected a positive number of timed steps (got {steps}); give for example "
                        f"--steps 50")


@app.command()
@_user_errors
def bench(
    particles: Annotated[
        Optional[int], typer.Option("--particles", "-n", min=1, help="Particles in the benchmark box.", show_default=False)
    ] = None,
    threads: Annotated[
        Optional[str], typer.Option("--threads", metavar="LIST", help="Thread counts, e.g. 1,2 (with --case or "
                                    "--from: one count).", show_default=False)
    ] = None,
    steps: Annotated[Optional[int], typer.Option("--steps", help="Timed steps [default: 20, the suite 10].",
                                                 show_default=False)] = None,
    model: Annotated[Optional[str], typer.Option("--model", help="newtonian or xpp (one mode) [default: newtonian].",
                                                 show_default=False)] = None,
    gradient: Annotated[Optional[str], typer.Option("--gradient", help="tsph, kgc or csph [default: tsph].",
                                                    show_default=False)] = None,
    precision: Annotated[Optional[str], typer.Option("--precision", help="float64 or float32 (scheme.precision) "
                                                     "[default: float64].", show_default=False)] = None,
    viscosity: Annotated[Optional[str], typer.Option("--viscosity", help="morris, stress or split "
                                                     "(scheme.viscous_form) [default: morris].",
                                                     show_default=False)] = None,
    integrator: Annotated[Optional[str], typer.Option(
        "--integrator", help="predictor_corrector or extrapolated_midpoint (time.integrator) "
                             "[default: predictor_corrector].", show_default=False)] = None,
    run_suite: Annotated[
        bool, typer.Option("--suite", help="Newtonian TSPH and CSPH, XPP CSPH and the paper's Table 1 drop, "
                                           "side by side (takes several minutes).")
    ] = False,
    case: Annotated[Optional[Path], typer.Option("--case", metavar="CASE", help="Time this case's own step loop "
                                                 "instead of the bench box (with --set overrides).",
                                                 show_default=False)] = None,
    source: Annotated[Optional[Path], typer.Option("--from", metavar="RUN_OR_CHECKPOINT", help="Time the steps from "
                                                   "a checkpoint (a run folder: its latest), restored as csph restart "
                                                   "restores it.", show_default=False)] = None,
    warmup: Annotated[int, typer.Option("--warmup", help="With --case or --from: untimed steps first "
                                        "(compilation, the first neighbour-list build).")] = 3,
    set_: SetOption = None,
) -> None:
    """Time the step loop of a 3D box with walls (particle-steps per second), or with --case / --from that of
    a case or a checkpoint, the time split into pair loops, neighbour search, viscous solver and the rest."""
    _positive_steps(steps)
    box_options = {"--particles": particles, "--model": model, "--gradient": gradient, "--precision": precision,
                   "--viscosity": viscosity, "--integrator": integrator}
    if case is not None or source is not None:
        given = [name for name, value in box_options.items() if value is not None] + (["--suite"] if run_suite else [])
        if given:
            raise CsphError(f"{', '.join(given)}: an option of the bench box, not of --case or --from; set the case's "
                            f"own fields with --set (e.g. --set time.integrator=extrapolated_midpoint)")
        if warmup < 0:
            raise CsphError(f"--warmup: expected a number of untimed steps, 0 or more (got {warmup}); give for "
                            f"example --warmup 3")
        count = None
        if threads is not None:
            counts = _parse_threads(threads)
            import numba

            if len(counts) != 1 or counts[0] > numba.config.NUMBA_NUM_THREADS:
                raise CsphError(f"--threads: with --case or --from give one thread count, at most "
                                f"{numba.config.NUMBA_NUM_THREADS} (NUMBA_NUM_THREADS) (got {threads!r}); time "
                                f"other counts in separate commands")
            count = counts[0]
        from csph.case_bench import main as case_bench

        case_bench(case, source, tuple(set_ or ()), steps if steps is not None else 20, warmup, count)
        return
    if set_:
        raise CsphError("--set: changes a case given with --case or --from; the bench box takes --model, --gradient, "
                        "--precision, --viscosity and --integrator")
    if run_suite:
        from csph.bench import suite

        kwargs = {}
        if threads is not None:
            kwargs["threads"] = _parse_threads(threads)
        if steps is not None:
            kwargs["steps"] = steps
        if particles is not None:
            kwargs["particles"] = particles
        suite(**kwargs)
        return
    model, gradient, precision, viscosity, integrator = (
        value if value is not None else BOX_DEFAULTS[key] for key, value in
        (("model", model), ("gradient", gradient), ("precision", precision), ("viscous_form", viscosity),
         ("integrator", integrator)))
    if model not in ("newtonian", "xpp"):
        raise CsphError(f"--model: expected newtonian or xpp (got {model!r})")
    if gradient not in ("tsph", "kgc", "csph"):
        raise CsphError(f"--gradient: expected tsph, kgc or csph (got {gradient!r})")
    if precision not in ("float64", "float32"):
        raise CsphError(f"--precision: expected float64 or float32 (got {precision!r})")
    if viscosity not in ("morris", "stress", "split"):
        raise CsphError(f"--viscosity: expected morris, stress or split (got {viscosity!r})")
    if integrator not in ("predictor_corrector", "extrapolated_midpoint"):
        raise CsphError(f"--integrator: expected predictor_corrector or extrapolated_midpoint (got {integrator!r})")
    kwargs: dict = {"model": model, "gradient": gradient, "precision": precision, "viscous_form": viscosity,
                    "integrator": integrator}
    if particles is not None:
        kwargs["particles"] = particles
    if threads is not None:
        kwargs["threads"] = _parse_threads(threads)
    if steps is not None:
        kwargs["steps"] = steps
    from csph.bench import main as bench_main

    bench_main(**kwargs)


if __name__ == "__main__":  # pragma: no cover
    app()
