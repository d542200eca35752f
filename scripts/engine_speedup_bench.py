"""The bench box against an earlier commit's code, side by side in one run (issue 7's speed target: 3D
Newtonian TSPH at twice the figure of the engine issue's end, stop 15, commit e15331b).

Checks the baseline commit out into a temporary git worktree and times `csph.bench._measure` (the bench
box: 100,000 fluid and 50,616 wall particles, Newtonian TSPH, 10 steps) in fresh processes that alternate
between the baseline's code (predictor-corrector) and this tree's (predictor-corrector and extrapolated
midpoint), for each thread count and round, then prints the figures and the ratios to the baseline.

    python scripts/engine_speedup_bench.py [--baseline e15331b] [--rounds 3] [--threads 1,2]

Run it on an idle machine: the rounds alternate so that the machine's drift enters both sides alike.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def measure(code_root: Path, threads: int, integrator: str, particles: int, steps: int) -> float:
    # the baseline's _measure may predate the integrator argument: pass it only where it is not the default
    extra = "" if integrator == "predictor_corrector" else f", integrator={integrator!r}"
    code = (f"import json, csph.bench as b; r = b._measure({particles}, {steps}{extra}); "
            f"print(json.dumps(r['particle_steps_per_second']))")
    env = dict(os.environ, PYTHONPATH=str(code_root), NUMBA_NUM_THREADS=str(threads))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True,
                         cwd=tempfile.gettempdir())
    return float(json.loads(out.stdout.strip().splitlines()[-1]))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--baseline", default="e15331b", help="the commit to compare with (default: stop 15's)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--particles", type=int, default=100_000)
    ap.add_argument("--steps", type=int, default=10)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "baseline"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(tree), args.baseline],
                       check=True, capture_output=True)
        try:
            variants = [("baseline", tree, "predictor_corrector"), ("this tree", ROOT, "predictor_corrector"),
                        ("this tree", ROOT, "extrapolated_midpoint")]
            figures = {}
            for threads in (int(t) for t in args.threads.split(",")):
                for _ in range(args.rounds):
                    for label, root, integrator in variants:
                        value = measure(root, threads, integrator, args.particles, args.steps)
                        figures.setdefault((label, integrator, threads), []).append(value)
                        print(f"{label} {integrator} {threads} thread(s): {value:.4g}", flush=True)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)], capture_output=True)
    print(f"\n| code | integrator | threads | particle-steps/s (rounds) | mean / baseline mean |")
    print("|---|---|---|---|---|")
    for (label, integrator, threads), values in figures.items():
        base = figures[("baseline", "predictor_corrector", threads)]
        ratio = (sum(values) / len(values)) / (sum(base) / len(base))
        print(f"| {label} | {integrator} | {threads} | {', '.join(f'{v:.4g}' for v in values)} | {ratio:.3f} |")


if __name__ == "__main__":
    main()
