"""Mid-fill checkpoints of the filling scenes, so that `csph bench --from` can time a partly filled mould.

    python benchmarks/mid_fill_checkpoints.py [--end 0.05] [--every T] [--output runs/mid_fill]
                                              [--case two_inlet --case jet_coiling] [--set PATH=VALUE ...]
                                              [--overwrite]

runs each case (NAME.yaml in cases/) with `csph run` to t = END into OUTPUT/NAME, with a checkpoint every T of
simulated time (default: only the one at the end) and every checkpoint kept, then prints the command that
times the state at END:

    csph bench --case cases/two_inlet.yaml --from runs/mid_fill/two_inlet --steps 50

(`--from RUN` takes the run's latest checkpoint; RUN/checkpoints/checkpoint_*.h5 names an earlier one.)
With `--set` overrides other than the end time and the output intervals, give the same `--set` to the
bench, or `--from` alone, which takes the case the checkpoint ran.

At the shipped resolutions t = 0.05 s takes tens of minutes (two_inlet) to about an hour (jet_coiling) on
one core; `csph validate cases/two_inlet.yaml --set time.end=0.05` estimates it. A quick check of the commands
at the test suite's coarse resolution (tests/coarse_cases.py):

    python benchmarks/mid_fill_checkpoints.py --case two_inlet --end 0.002 --output /tmp/mid_fill \\
        --set particles.spacing=0.002 --set walls.0.max=[0.024,0.012,0.02] \\
        --set inlets.0.centre=[0.006,0.006,0.02] --set inlets.1.centre=[0.018,0.006,0.02] \\
        --set inlets.0.diameter=0.006 --set inlets.1.diameter=0.006
"""

from __future__ import annotations

import argparse
import math
import shlex
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def run_command(case: Path, out: Path, end: float, every: float | None, sets: list[str], overwrite: bool) -> list[str]:
    kept = math.ceil(end / every) + 1 if every else 1
    command = [sys.executable, "-m", "csph", "run", str(case), "--output", str(out), "--no-progress",
               "--set", f"time.end={end!r}", "--set", f"output.checkpoints_kept={kept}"]
    if every:
        command += ["--set", f"output.checkpoint_every={every!r}"]
    for s in sets:
        command += ["--set", s]
    if overwrite:
        command.append("--overwrite")
    return command


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--case", action="append", dest="cases", metavar="NAME",
                        help="A case of cases/ by name; repeatable [default: two_inlet and jet_coiling].")
    parser.add_argument("--end", type=float, default=0.05, help="End time of the runs [s] (default 0.05).")
    parser.add_argument("--every", type=float, default=None, help="Checkpoint interval of simulated time [s] "
                        "(default: the checkpoint at the end only).")
    parser.add_argument("--output", type=Path, default=Path("runs/mid_fill"), help="Folder of the runs "
                        "(default runs/mid_fill); each case runs into OUTPUT/NAME.")
    parser.add_argument("--set", action="append", dest="sets", default=[], metavar="PATH=VALUE",
                        help="An override for every run, as csph run takes it; repeatable.")
    parser.add_argument("--overwrite", action="store_true", help="Replace runs this script made before.")
    opts = parser.parse_args(argv)
    if not opts.end > 0 or (opts.every is not None and not opts.every > 0):
        parser.error("--end and --every must be positive")
    names = opts.cases or ["two_inlet", "jet_coiling"]
    benches = []
    for name in names:
        case = REPO / "cases" / f"{name}.yaml"
        if not case.is_file():
            parser.error(f"--case {name}: no {case}")
        out = opts.output / name
        command = run_command(case, out, opts.end, opts.every, opts.sets, opts.overwrite)
        print("$ " + shlex.join(["csph", *command[3:]]), flush=True)
        done = subprocess.run(command)
        if done.returncode != 0:
            print(f"mid_fill_checkpoints: the run of {name} exited {done.returncode}", file=sys.stderr)
            return done.returncode
        sets = [x for s in opts.sets for x in ("--set", s)]
        benches.append(shlex.join(["csph", "bench", "--case", str(case.relative_to(REPO)), *sets, "--from", str(out),
                                   "--steps", "50"]))
    print("time the states at t = %g s with:" % opts.end)
    for b in benches:
        print("  " + b)
    return 0


if __name__ == "__main__":
    sys.exit(main())
