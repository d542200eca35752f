"""The jet's fall before its first impact, TSPH against CSPH under refinement (paper Fig. 17; the
advice of docs/accuracy-vs-cost.md for fills at Re below 1).

Runs cases/jet_coiling.yaml (Newtonian, Re = 0.4, L_z / D = 17.5) from the start until the front
reaches the floor, at D / n for each n of --across and each scheme of --gradient, and records the
jet length (the front's distance below the nozzle, fluid within 2 D of the axis) every millisecond
and the time of the first impact (the front within d0 / 2 of the floor's first fluid row). Until the
impact only the falling column matters, so the box is narrowed to 2.5 D on each side of the axis
(--half-width), which cuts the wall particles by about 6; nothing of the fluid comes near those
walls before the impact.

Each run is kept as JSON in --output, so the script resumes and a finer level can be added later:

    python studies/jet_length_convergence.py --across 4,6,8 --gradient tsph,csph
    python studies/jet_length_convergence.py --report   # the table from what has run

The error of each run is taken against the finest CSPH run (a converged numerical reference, not an
experiment: the jet has no analytic solution), in the impact time and in the largest difference of
the jet-length curve over the fall, relative to the fall height.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from csph.case.loader import load_case
from csph.engine.simulation import Simulation

D, HEIGHT, AXIS = 0.004, 0.07, (0.025, 0.025)
SAMPLE = 1e-3  # [s]


def run(across: int, gradient: str, half_width: float, extra: tuple[str, ...] = ()) -> dict:
    d0 = D / across
    lo = [AXIS[0] - half_width, AXIS[1] - half_width, 0.0]
    hi = [AXIS[0] + half_width, AXIS[1] + half_width, HEIGHT]
    overrides = [f"particles.spacing={d0!r}", f"scheme.gradient={gradient}", f"walls.0.min={lo}",
                 f"walls.0.max={hi}", "time.end=0.2", *extra]
    case = load_case("cases/jet_coiling.yaml", overrides).case
    start = time.perf_counter()
    sim = Simulation(case)
    setup = time.perf_counter() - start
    floor = 0.5 * d0  # the lowest fluid row above the floor wall (fluid fills from d0 / 2)
    reach = HEIGHT - floor
    times, lengths = [0.0], [0.0]
    t0 = time.perf_counter()
    while True:
        sim.advance_to(sim.time + SAMPLE)
        s = sim.state
        fluid = s.kind[: s.n_owned] == 0
        x = s.position[: s.n_owned][fluid]
        near = np.hypot(x[:, 0] - AXIS[0], x[:, 1] - AXIS[1]) < 2 * D
        length = float(HEIGHT - x[near, 2].min()) if near.any() else 0.0
        times.append(sim.time)
        lengths.append(length)
        if length >= reach - 0.5 * d0 or sim.time > 0.15:
            break
    seconds = time.perf_counter() - t0
    # the impact: the curve's crossing of the front's last reach (linear between samples)
    target = reach - 0.5 * d0
    k = int(np.argmax(np.asarray(lengths) >= target))
    impact = float(np.interp(target, [lengths[k - 1], lengths[k]], [times[k - 1], times[k]])) if k else float("nan")
    return dict(across=across, gradient=gradient, spacing=d0, half_width=half_width, overrides=list(extra),
                times=times, lengths=lengths, impact=impact, seconds=seconds, setup_seconds=setup,
                steps=sim.step_count, evaluations=sim.system.evaluations, particles=sim.particle_count,
                fluid=int(np.count_nonzero(sim.state.kind[: sim.state.n_owned] == 0)),
                density_error=float(sim.integrator.density_error))


def report(results: list[dict]) -> None:
    csph_runs = sorted((r for r in results if r["gradient"] == "csph"), key=lambda r: r["across"])
    if not csph_runs:
        print("no CSPH run yet")
        return
    ref = csph_runs[-1]
    grid = np.arange(0.0, ref["impact"], SAMPLE)
    ref_curve = np.interp(grid, ref["times"], ref["lengths"])
    print(f"reference: CSPH at D/{ref['across']} (impact at {ref['impact'] * 1e3:.2f} ms)")
    print("| D/n | scheme | impact ms | impact error | largest jet-length difference / L_z | steps | wall s |")
    print("|---|---|---|---|---|---|---|")
    for r in sorted(results, key=lambda r: (r["across"], r["gradient"])):
        curve = np.interp(grid, r["times"], r["lengths"])
        diff = float(np.abs(curve - ref_curve).max()) / HEIGHT
        err = (r["impact"] - ref["impact"]) / ref["impact"]
        print(f"| {r['across']} | {r['gradient']} | {r['impact'] * 1e3:.2f} | {err:+.2%} | {diff:.2%} | "
              f"{r['steps']} | {r['seconds']:.0f} |")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--across", default="4,6,8", help="particles across the nozzle, comma-separated")
    ap.add_argument("--gradient", default="tsph,csph")
    ap.add_argument("--half-width", type=float, default=2.5 * D, help="half the narrowed box's width [m]")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a further case override")
    ap.add_argument("--output", type=Path, default=Path("runs/jet_length"))
    ap.add_argument("--report", action="store_true", help="only print the table of the runs kept")
    args = ap.parse_args()
    args.output.mkdir(parents=True, exist_ok=True)
    if not args.report:
        for n in (int(x) for x in args.across.split(",")):
            for gradient in args.gradient.split(","):
                tag = "_".join([f"D{n}", gradient, *[s.replace("=", "-").replace(".", "_") for s in args.set]])
                path = args.output / f"{tag}.json"
                if path.exists():
                    continue
                result = run(n, gradient, args.half_width, tuple(args.set))
                path.write_text(json.dumps(result))
                print(f"# D/{n} {gradient}: impact {result['impact'] * 1e3:.2f} ms, {result['steps']} steps, "
                      f"{result['seconds']:.0f} s", flush=True)
    report([json.loads(p.read_text()) for p in sorted(args.output.glob("*.json"))])


if __name__ == "__main__":
    main()
