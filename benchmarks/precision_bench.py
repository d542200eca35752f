"""Speed and memory of the options that trade accuracy or robustness for cost, side by side in one
process (timed loops interleaved, fastest of the rounds): float64 against float32 (scheme.precision)
for Newtonian TSPH and XPP CSPH, and the direct against the log-conformation polymer update
(scheme.polymer_stress_form), on `csph bench`'s 3D box with walls.

    python benchmarks/precision_bench.py [--particles 100000] [--steps 10] [--rounds 3]

Prints a table and writes benchmarks/results/precision_bench.json. Uses every numba thread (NUMBA_NUM_THREADS).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from csph.bench import _measure_interleaved

VARIANTS = [
    ("newtonian", "tsph", "float64"),
    ("newtonian", "tsph", "float32"),
    ("xpp", "csph", "float64"),
    ("xpp", "csph", "float32"),
    ("xpp", "csph", "float64", "log_conformation"),
]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=100_000)
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    results = _measure_interleaved(args.particles, args.steps, VARIANTS, args.rounds)
    base = {}
    print(f"{'model':10} {'gradient':8} {'precision':9} {'polymer update':16} {'particle-steps/s':>16} "
          f"{'ratio':>6} {'bytes/particle':>14}")
    for r in results:
        key = (r["model"], r["gradient"])
        base.setdefault(key, r)
        ratio = r["particle_steps_per_second"] / base[key]["particle_steps_per_second"]
        form = r["polymer_stress_form"] if r["model"] != "newtonian" else "-"
        print(f"{r['model']:10} {r['gradient']:8} {r['precision']:9} {form:16} "
              f"{r['particle_steps_per_second']:16.3g} {ratio:6.2f} {r['bytes_per_particle']:14.0f}")
    out = Path(__file__).parent / "results" / "precision_bench.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(results, indent=1))
    print(f"threads {results[0]['threads']}, {results[0]['particles']} particles, {args.steps} steps x "
          f"{args.rounds} rounds; written {out}")


if __name__ == "__main__":
    main()
