"""The round jet's coil under each time treatment, over the kick seeds: explicit or implicit solvent
viscosity, the predictor-corrector or the extrapolated midpoint (docs/accuracy-vs-cost.md, "Implicit
solvent viscosity").

    python studies/jet_coiling_time_treatment.py [--seeds 1,2,3] [--spacing 1e-3] [--end 0.45]
        [--variants explicit,predictor_corrector implicit,extrapolated_midpoint ...] [--output runs/coil_time]

cases/jet_coiling.yaml (Newtonian, Re 0.4) at D / 4 by default: each seed and variant runs with `csph run`
into OUTPUT/VISCOSITY-INTEGRATOR-seedS, and from the jet's landing to the end the contact point's distance
from the axis gives a median, an amplitude (90th percentile) and a largest value, in widths D, as
`csph info` reports them. A run folder that already reached the end time is read, not run again, so the
study may be stopped and continued. About 10 to 15 minutes a run at D / 4 on one core; run with
NUMBA_NUM_THREADS=1 beside other work.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from csph.analysis.fill import contact_after_landing, excursion_amplitude
from csph.io.diagnostics import read_diagnostics

CASE = Path(__file__).resolve().parents[1] / "cases" / "jet_coiling.yaml"
D = 0.004
VARIANTS = ["explicit,predictor_corrector", "implicit,extrapolated_midpoint"]


def finished(run: Path, end: float) -> bool:
    diagnostics = run / "diagnostics.csv"
    if not diagnostics.is_file():
        return False
    times = read_diagnostics(diagnostics)["time"]
    return len(times) > 0 and times[-1] >= end * (1 - 1e-9)


def coil(run: Path) -> tuple[float, float, float, float, int]:
    """(landing time, median, amplitude, largest excursion in D, steps) of a finished run."""
    diag = read_diagnostics(run / "diagnostics.csv")
    landing = contact_after_landing(diag["inlet0_jet_length"], diag["inlet0_excursion"], diag["time"])
    if landing is None:
        raise SystemExit(f"{run}: the jet never left the exit")
    landed, after = landing
    return (landed, float(np.median(after)) / D, excursion_amplitude(after) / D, float(after.max()) / D,
            int(diag["step"][-1]))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="1,2,3")
    parser.add_argument("--spacing", type=float, default=1e-3)
    parser.add_argument("--end", type=float, default=0.45)
    parser.add_argument("--variants", nargs="+", default=VARIANTS)
    parser.add_argument("--output", type=Path, default=Path("runs/coil_time"))
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    rows = []
    for variant in args.variants:
        viscosity, integrator = variant.split(",")
        for seed in seeds:
            run = args.output / f"{viscosity}-{integrator}-seed{seed}"
            seconds = float("nan")
            if not finished(run, args.end):
                start = time.perf_counter()
                command = [sys.executable, "-m", "csph", "run", str(CASE), "--output", str(run), "--overwrite",
                           "--no-progress", "--set", f"particles.spacing={args.spacing!r}",
                           "--set", f"time.end={args.end!r}", "--set", f"inlets.0.perturbation.seed={seed}",
                           "--set", f"time.viscosity={viscosity}", "--set", f"time.integrator={integrator}"]
                if subprocess.run(command, check=False).returncode != 0:
                    raise SystemExit(f"the run into {run} failed")
                seconds = time.perf_counter() - start
            rows.append((viscosity, integrator, seed, *coil(run), seconds))
            print(f"{run}: landed at {rows[-1][3]:.3f} s, median {rows[-1][4]:.2f} D, amplitude "
                  f"{rows[-1][5]:.2f} D, at most {rows[-1][6]:.2f} D, {rows[-1][7]} steps", flush=True)
    print("| viscosity, integrator | seed | median / D | amplitude / D | largest / D | steps | seconds |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for viscosity, integrator, seed, _, median, amplitude, largest, steps, seconds in rows:
        print(f"| {viscosity}, {integrator.replace('_', ' ')} | {seed} | {median:.2f} | {amplitude:.2f} | "
              f"{largest:.2f} | {steps} | {seconds:.0f} |")


if __name__ == "__main__":
    main()
