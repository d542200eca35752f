"""`csph study`: the matrix of variants of a case, each run measured for its error and its cost.

Each variant runs in its own process (so its time and peak memory are its own, and a variant that
blows up stops only itself) and leaves `STUDY/variants/NAME/result.json`; a variant whose result is
there is not run again, so an interrupted study resumes where it stopped. The study writes
`study.csv`, `study.md` (a table, the Pareto front marked) and `study.png` (error against wall time).
"""

from __future__ import annotations

import csv
import itertools
import json
import re
import subprocess
import sys
import time
from pathlib import Path

import yaml

from csph.errors import CsphError
from csph.io.output import claim_folder

COLUMNS = ("variant", "status", "error", "max_density_error", "run_seconds", "wall_seconds", "setup_seconds", "steps", "particles",
           "particle_steps", "evaluations",
           "peak_memory_bytes", "state_bytes", "pareto")


def parse_vary(texts) -> list[tuple[str, list]]:
    """`key=v1,v2,...` options into (dotted key, values read as YAML)."""
    out = []
    for text in texts or []:
        if "=" not in text:
            raise CsphError(f"--vary {text!r}: expected KEY=V1,V2,... such as particles.spacing=0.02,0.01")
        key, values = text.split("=", 1)
        items = [yaml.safe_load(v) for v in values.split(",") if v.strip()]
        if not key.strip() or not items:
            raise CsphError(f"--vary {text!r}: expected KEY=V1,V2,... with at least one value")
        out.append((key.strip(), items))
    return out


def variant_name(choice: dict) -> str:
    text = "__".join(f"{k}={v}" for k, v in choice.items()) or "base"
    return re.sub(r"[^A-Za-z0-9_.=+-]", "_", text)


def run_study(case: Path, vary, sets=(), output: Path | None = None, progress=print) -> Path:
    from csph.analysis.study_references import REFERENCES
    from csph.case.loader import load_case

    base = load_case(case, tuple(sets))
    if base.case.name not in REFERENCES:
        raise CsphError(f"study: the case {base.case.name!r} has no reference to measure its error against; "
                        f"csph study knows {', '.join(sorted(REFERENCES))} (the case's name field)")
    out = Path(output) if output is not None else Path("studies") / base.case.name
    keys = [k for k, _ in vary]
    choices = [dict(zip(keys, combo)) for combo in itertools.product(*[v for _, v in vary])]
    for choice in choices:  # every variant must load before any runs
        load_case(case, tuple(sets) + tuple(f"{k}={json.dumps(v)}" for k, v in choice.items()))
    # a study writes study.csv, study.md, study.png and variants/ into its folder: only into one of its own
    claim_folder(out, "study", "study")
    (out / "variants").mkdir(exist_ok=True)
    rows = []
    for k, choice in enumerate(choices):
        name = variant_name(choice)
        folder = out / "variants" / name
        result_file = folder / "result.json"
        if result_file.is_file():
            progress(f"[{k + 1}/{len(choices)}] {name}: done before, kept")
        else:
            folder.mkdir(parents=True, exist_ok=True)
            overrides = list(sets) + [f"{key}={json.dumps(v)}" for key, v in choice.items()]
            progress(f"[{k + 1}/{len(choices)}] {name}: running")
            done = subprocess.run([sys.executable, "-m", "csph.study", str(Path(case).resolve()), str(result_file),
                                   *overrides], capture_output=True, text=True)
            if done.returncode != 0 and not result_file.is_file():
                result_file.write_text(json.dumps({"status": "failed", "message": done.stderr.strip()[-2000:]}))
        result = json.loads(result_file.read_text())
        rows.append(dict(choice=choice, variant=name, **result))
    _mark_pareto(rows)
    _write_tables(out, rows, keys, base)
    return out


def _mark_pareto(rows) -> None:
    """A finished variant is on the Pareto front when no other is both cheaper and more accurate. The
    cost is the time stepping (run_seconds: wall time less set-up and compilation, which a real run
    pays once and a short study variant pays in full)."""
    finished = [r for r in rows if r.get("status") == "finished"]
    for r in rows:
        r["pareto"] = r in finished and not any(
            o is not r and o["run_seconds"] <= r["run_seconds"] and o["error"] <= r["error"]
            and (o["run_seconds"] < r["run_seconds"] or o["error"] < r["error"]) for o in finished)


def _write_tables(out: Path, rows, keys, base) -> None:
    with open(out / "study.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(list(keys) + list(COLUMNS))
        for r in rows:
            writer.writerow([r["choice"][k] for k in keys] + [r.get(c, "") for c in COLUMNS])
    measure_text = next((r["measure"] for r in rows if r.get("measure")), "")
    lines = [f"# Study of {base.case.name}", "", measure_text, "",
             "| " + " | ".join(list(keys) + ["status", "error", "max density error", "run s", "particle-steps",
                                             "evaluations", "peak memory MB", "Pareto"]) + " |",
             "|" + "---|" * (len(keys) + 8)]
    for r in rows:
        finished = r.get("status") == "finished"
        lines.append("| " + " | ".join([str(r["choice"][k]) for k in keys] + [
            r.get("status", "?"), f"{r['error']:.3g}" if finished else "-",
            f"{r['max_density_error']:.3g}" if finished and "max_density_error" in r else "-",
            f"{r['run_seconds']:.2f}" if finished else "-", f"{r['particle_steps']:.3g}" if finished else "-",
            str(r["evaluations"]) if finished and "evaluations" in r else "-",
            f"{r['peak_memory_bytes'] / 1e6:.0f}" if finished else "-", "yes" if r.get("pareto") else ""]) + " |")
    failed = [r for r in rows if r.get("status") != "finished"]
    for r in failed:
        lines.append(f"\n{r['variant']}: {r.get('status')}: {r.get('message', '')[:500]}")
    (out / "study.md").write_text("\n".join(lines) + "\n")
    _plot(out, rows)


def _plot(out: Path, rows) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    finished = [r for r in rows if r.get("status") == "finished" and r["error"] > 0]
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for r in finished:
        ax.scatter(r["run_seconds"], r["error"], color="C3" if r["pareto"] else "C0", zorder=3)
        ax.annotate(", ".join(str(v) for v in r["choice"].values()), (r["run_seconds"], r["error"]), fontsize=7,
                    xytext=(3, 3), textcoords="offset points")
    front = sorted((r for r in finished if r["pareto"]), key=lambda r: r["run_seconds"])
    if front:
        ax.plot([r["run_seconds"] for r in front], [r["error"] for r in front], color="C3", label="Pareto front")
        ax.legend()
    ax.set_xscale("log")
    ax.set_yscale("log")
    from matplotlib.ticker import NullFormatter

    ax.xaxis.set_minor_formatter(NullFormatter())  # decades only: the minor labels overlap
    ax.set_xlabel("time stepping, wall clock [s] (set-up and compilation excluded)")
    ax.set_ylabel("error [-]")
    if finished:
        ax.set_title(", ".join(finished[0]["choice"]) or finished[0]["variant"], fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "study.png", dpi=120)
    plt.close(fig)


def run_variant(case: str, result_file: str, overrides) -> None:
    """One variant, in this process: run it against its reference and write result.json."""
    import resource

    from csph.analysis.study_references import REFERENCES
    from csph.case.loader import load_case
    from csph.engine.simulation import Simulation
    from csph.errors import SimulationError

    t0 = time.perf_counter()
    result: dict = {}
    try:
        loaded = load_case(case, tuple(overrides))
        sim = Simulation(loaded.case)
        setup = time.perf_counter() - t0
        peak = {"density_error": sim.integrator.density_error}
        plain_step = sim.step

        def step(dt_max=None):  # the largest density error of the run, for the stability tables
            dt = plain_step(dt_max)
            peak["density_error"] = max(peak["density_error"], sim.integrator.density_error)
            return dt

        sim.step = step
        error, meaning = REFERENCES[loaded.case.name](sim)
        wall = time.perf_counter() - t0
        result = {"status": "finished", "error": float(error), "measure": meaning, "wall_seconds": wall,
                  "run_seconds": wall - setup, "max_density_error": float(peak["density_error"]),
                  "setup_seconds": setup, "steps": sim.step_count, "particles": sim.particle_count,
                  "particle_steps": sim.step_count * sim.particle_count,
                  # right-hand-side evaluations: the cost in units that do not drift with the machine (two a
                  # step for the predictor-corrector, one for the extrapolated midpoint)
                  "evaluations": sim.system.evaluations,
                  "state_bytes": sim.state.nbytes() + sim.system.neighbours.nbytes()}
    except SimulationError as e:
        result = {"status": "blow-up", "message": str(e)}
    except CsphError as e:
        result = {"status": "refused", "message": str(e)}
    result["peak_memory_bytes"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    result["overrides"] = list(overrides)
    Path(result_file).write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    run_variant(sys.argv[1], sys.argv[2], sys.argv[3:])
