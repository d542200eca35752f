"""What two neighbour-list rules buy (docs/performance.md), each measured on and off side by side.

- `relative`: the paper's Table 1 drop (CSPH, 112,543 particles, steps of 1e-5 s) with the Verlet
  test alone and with the relative motion test as well: time per step and list builds.
- `walls`: the bench box (100,000 fluid, 50,616 wall particles) with wall rows listing every
  neighbour and only their fluid ones: time per step and pairs per particle.

Both variants live in one process and run alternately, rounds of `--steps` steps, because this
machine's speed drifts by tens of percent within minutes.

    python benchmarks/neighbour_rules_bench.py [relative|walls|both] [--rounds 6] [--steps 5]
"""

from __future__ import annotations

import argparse
import time

from csph.bench import bench_case, table1_case
from csph.engine.simulation import Simulation


def compare(make_case, name, setting, rounds: int, steps: int):
    """Time `rounds` alternating rounds of `steps` steps of the case with `setting` False and True."""
    sims = {}
    for on in (True, False):
        sim = Simulation(make_case())
        setattr(sim.system.neighbours, setting, on)
        sim.system.neighbours.reference_position = None  # the first list under this rule
        sim.step()
        sims[on] = sim
    builds = {on: sim.system.neighbours.builds for on, sim in sims.items()}
    times = {True: [], False: []}
    for k in range(rounds):
        for on in ((True, False) if k % 2 == 0 else (False, True)):
            sim = sims[on]
            t0 = time.perf_counter()
            for _ in range(steps):
                sim.step()
            times[on].append((time.perf_counter() - t0) / steps)
    for on in (False, True):
        nl = sims[on].system.neighbours
        print(f"{name}, {setting} = {on}: {1000 * min(times[on]):.0f} ms per step (best round), "
              f"{1000 * sum(times[on]) / rounds:.0f} ms mean; {nl.builds - builds[on]} list builds in "
              f"{rounds * steps} steps; {nl.pairs / sims[on].state.n_owned:.1f} pairs per particle", flush=True)
    print(f"{name}: off / on = {sum(times[False]) / sum(times[True]):.3f} (means), "
          f"{min(times[False]) / min(times[True]):.3f} (best rounds)", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("which", nargs="?", default="both", choices=["relative", "walls", "both"])
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--steps", type=int, default=5)
    args = ap.parse_args()
    if args.which in ("relative", "both"):
        compare(lambda: table1_case("csph"), "Table 1 drop, CSPH", "relative", args.rounds, args.steps)
    if args.which in ("walls", "both"):
        compare(lambda: bench_case(100_000, "newtonian", "tsph"), "bench box, Newtonian TSPH",
                "boundary_fluid_only", args.rounds, args.steps)


if __name__ == "__main__":
    main()
