"""How long a case will take to run: estimated steps times particles divided by a throughput.

The throughput (particle-steps per second) is the one the last `csph bench` measured on this machine,
which it records in `$XDG_CACHE_HOME/csph/bench.json` (`~/.cache/csph/bench.json` by default), or,
when this machine has no record, CONSERVATIVE_RATE. A case whose scheme the bench did not time is scaled
by RELATIVE_COST, the ratios measured side by side in docs/performance.md.
"""

from __future__ import annotations

import json
import os
import socket
import sys
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

# particle-steps/s of Newtonian TSPH with the predictor-corrector when this machine has no bench record:
# half of what one core of the 2-core development machine gives for the bench box when idle (1.0e6,
# docs/performance.md), so that most machines run faster than estimated
CONSERVATIVE_RATE = 5.0e5

# start-up, on top of the stepping: set-up and the numba compilation of the kernels a case needs
# (docs/performance.md: 15 to 45 s with an empty cache, 1 to 2 s with a warm one)
COLD_START_SECONDS = (15, 45)
WARM_START_SECONDS = (1, 2)

# cost per particle-step relative to Newtonian TSPH with the predictor-corrector, float64, from the
# side-by-side runs of docs/performance.md: CSPH 53 to 60 % of TSPH's throughput, XPP CSPH 43 to 45 % (a
# polymer mode costs about 1.3 times), the log-conformation update 72 %, one evaluation a step instead
# of two (extrapolated midpoint) 2.0 times the throughput; an implicit solvent viscosity costs 2.5 (the
# two-inlet fill) to 4.3 (the melt jet, stress form with walls) times a step of the same integrator with
# explicit viscosity (csph bench --from on the scenes' checkpoints, docs/performance.md), 3 taken here
RELATIVE_COST = {"corrected_gradient": 1.6, "polymer_mode": 0.3, "log_conformation": 1.4,
                 "extrapolated_midpoint": 0.5, "implicit_viscosity": 3.0}


def record_path() -> Path:
    cache = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(cache) / "csph" / "bench.json"


def scheme_of(model: str, gradient: str, integrator: str, modes: int = 1,
              polymer_stress_form: str = "direct", precision: str = "float64", viscous_form: str = "morris",
              viscosity: str = "explicit") -> dict:
    """What the cost per particle-step depends on, as the bench record stores it (the precision and the
    viscous form only tell records apart: docs/performance.md has no ratio for the viscous form, and
    float32 costs what float64 does). An implicit viscosity adds its own key; the record of an explicit run
    has none."""
    viscoelastic = model != "newtonian"
    scheme = {"viscoelastic": viscoelastic, "modes": modes if viscoelastic else 0, "gradient": gradient,
              "integrator": integrator,
              "log_conformation": viscoelastic and polymer_stress_form == "log_conformation",
              "precision": precision, "viscous_form": viscous_form}
    if viscosity == "implicit":
        scheme["implicit_viscosity"] = True
    return scheme


def case_scheme(case) -> dict:
    return scheme_of(case.fluid.model, case.scheme.gradient, case.time.integrator,
                     len(case.fluid.modes or []), case.scheme.polymer_stress_form, case.scheme.precision,
                     case.scheme.viscous_form, case.time.viscosity)


def relative_cost(scheme: dict) -> float:
    """Cost per particle-step of `scheme` relative to Newtonian TSPH with the predictor-corrector."""
    cost = RELATIVE_COST["corrected_gradient"] if scheme["gradient"] != "tsph" else 1.0
    if scheme["viscoelastic"]:
        cost *= 1.0 + RELATIVE_COST["polymer_mode"] * max(1, scheme["modes"])
        if scheme["log_conformation"]:
            cost *= RELATIVE_COST["log_conformation"]
    if scheme["integrator"] == "extrapolated_midpoint":
        cost *= RELATIVE_COST["extrapolated_midpoint"]
    if scheme.get("implicit_viscosity"):
        cost *= RELATIVE_COST["implicit_viscosity"]
    return cost


def describe(scheme: dict) -> str:
    text = ("viscoelastic" if scheme["viscoelastic"] else "Newtonian") + " " + scheme["gradient"].upper()
    if scheme["log_conformation"]:
        text += " (log-conformation)"
    if scheme["integrator"] == "extrapolated_midpoint":
        text += ", extrapolated midpoint"
    if scheme.get("implicit_viscosity"):
        text += ", implicit viscosity"
    if scheme.get("viscous_form", "morris") != "morris":
        text += f", {scheme['viscous_form']} viscosity"
    if scheme.get("precision", "float64") != "float64":
        text += f", {scheme['precision']}"
    return text


def record_bench(results: list[dict], scheme: dict, path: Path | None = None) -> Path:
    """Keep this machine's bench figures (one entry per scheme, the latest) for csph validate."""
    path = path or record_path()
    try:
        data = json.loads(path.read_text())
        entries = [e for e in data.get("entries", []) if isinstance(e, dict)]
    except (OSError, ValueError, AttributeError):
        entries = []
    host = socket.gethostname()
    entries = [e for e in entries if not (e.get("host") == host and e.get("scheme") == scheme)]
    entries.append({
        "host": host,
        "cpus": os.cpu_count(),
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "scheme": scheme,
        "particles": results[0]["particles"],
        "rates": {str(r["threads"]): r["particle_steps_per_second"] for r in results},
    })
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"entries": entries}, indent=1) + "\n")
    return path


def _this_machines_entries(path: Path | None = None) -> list[dict]:
    try:
        data = json.loads((path or record_path()).read_text())
        entries = data["entries"]
    except (OSError, ValueError, KeyError, TypeError):
        return []
    host = socket.gethostname()
    return [e for e in entries if isinstance(e, dict) and e.get("host") == host and e.get("rates")
            and isinstance(e.get("scheme"), dict)]


def default_threads() -> int:
    """The thread count a run will use (NUMBA_NUM_THREADS, else every core this process may use), read as
    numba reads it: `csph validate` estimates a run's time without importing numba."""
    numba = sys.modules.get("numba")
    if numba is not None:
        return int(numba.config.NUMBA_NUM_THREADS)
    try:
        return int(os.environ["NUMBA_NUM_THREADS"])
    except (KeyError, ValueError):
        pass
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


@dataclass(frozen=True)
class RunTime:
    seconds: float  # of stepping, set-up and compilation excluded
    rate: float  # particle-steps/s assumed for this case
    basis: str  # where the rate comes from, in words
    measured: bool  # the rate comes from a bench on this machine


def estimate_run_time(case, steps: int, particles: float, threads: int | None = None,
                      path: Path | None = None) -> RunTime:
    """Seconds of stepping for `steps` steps of `particles` (the mean count over the run)."""
    threads = threads or default_threads()
    scheme = case_scheme(case)
    entries = _this_machines_entries(path)
    # the bench of this very scheme if there is one, else the latest, scaled by the measured ratios
    same = [e for e in entries if e["scheme"] == scheme]
    chosen = (same or sorted(entries, key=lambda e: e.get("date", "")))[-1:] if entries else []
    if chosen:
        entry = chosen[0]
        counts = sorted(int(t) for t in entry["rates"])
        used = max([t for t in counts if t <= threads] or counts[:1])
        rate = float(entry["rates"][str(used)]) * relative_cost(entry["scheme"]) / relative_cost(scheme)
        basis = (f"csph bench on this machine ({entry.get('date', '?')[:10]}, {describe(entry['scheme'])}, "
                 f"{entry.get('particles', 0):,} particles, {used} thread(s)"
                 + (f", this run {threads}" if used != threads else "") + ")")
        if entry["scheme"] != scheme:
            basis += (f", times {relative_cost(entry['scheme']) / relative_cost(scheme):.2g} for this case's "
                      f"{describe(scheme)} (docs/performance.md)")
        measured = True
    else:
        rate = CONSERVATIVE_RATE / relative_cost(scheme)
        basis = (f"no csph bench recorded on this machine: a conservative {rate_text(CONSERVATIVE_RATE)} "
                 f"particle-steps/s for Newtonian TSPH, half of one core of the 2-core development machine"
                 + (f", times {1 / relative_cost(scheme):.2g} for {describe(scheme)} (docs/performance.md)"
                    if relative_cost(scheme) != 1.0 else "")
                 + "; run csph bench once for this machine's figure")
        measured = False
    return RunTime(seconds=steps * particles / rate, rate=rate, basis=basis, measured=measured)


def rate_text(rate: float) -> str:
    """1.7e6 rather than 1.7e+06."""
    text = f"{rate:.2g}"
    if "e" not in text:
        return text
    mantissa, exponent = text.split("e")
    return f"{mantissa}e{int(exponent)}"


def human_seconds(s: float) -> str:
    if s < 90:
        return f"{s:.0f} s"
    if s < 600:
        return f"{s / 60:.1f} min"
    if s < 5400:
        return f"{s / 60:.0f} min"
    if s < 2 * 86400:
        return f"{s / 3600:.1f} h"
    return f"{s / 86400:.1f} days"
