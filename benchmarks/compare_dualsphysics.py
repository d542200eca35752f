"""csph on DualSPHysics 5.4's 3D CaseDambreak, beside the figures DualSPHysics's CPU solver recorded on the
2-core development machine (DUALSPHYSICS below; DualSPHysics itself is not installed beside csph).

DualSPHysics's case: a tank 1.6 x 0.67 x 0.4 m, a water column 0.4 x 0.67 x 0.3 m at dp = 0.0085 m (128,310
fluid particles, 171,496 with its single layer of boundary particles and a small obstacle), Wendland kernel,
h = 1.3 dp, Verlet stepping (one force evaluation per step), density diffusion 0.1. It ran 154 steps in
32.9 s on 2 threads (8.0e5 particle-steps/s counting every particle) and 77 steps in 27.2 s on 1 (4.85e5).

csph runs the same tank, column, spacing and kernel support, with c0 = 20 sqrt(g 0.3) as DualSPHysics's
coefsound 20 gives, the step its own CFL chooses, Molteni-Colagrossi density diffusion 0.1, artificial
viscosity 0.01 as DualSPHysics's default, and its own walls (enough layers to fill the support). The
obstacle is left out. csph's predictor-corrector evaluates the right-hand side twice a step, so the table
also gives force evaluations per second.

    python benchmarks/compare_dualsphysics.py [--threads 1,2] [--steps 154]

Each thread count runs in its own process; compilation and set-up are not timed.
"""

from __future__ import annotations

import argparse

from compare_pysph import run_worker, time_csph

G = 9.81
DP = 0.0085
DUALSPHYSICS = {  # threads: (particles, fluid particles, steps, seconds), DualSPHysics on the development machine
    1: (171_496, 128_310, 77, 27.2),
    2: (171_496, 128_310, 154, 32.9),
}


def csph_case() -> dict:
    return {
        "name": "dam_break_3d_dualsphysics", "dimension": 3,
        "particles": {"spacing": DP, "smoothing_ratio": 1.3},
        "fluid": {"density": 1000.0, "kinematic_viscosity": 1.0e-6},
        "equation_of_state": {"form": "tait", "sound_speed": 20.0 * (G * 0.3) ** 0.5, "tait_exponent": 7.0},
        "scheme": {"density_diffusion": {"form": "molteni_colagrossi", "coefficient": 0.1},
                   "artificial_viscosity": {"coefficient": 1.0, "alpha": 0.01}},
        "time": {"end": 1.0},
        "body_force": [0.0, 0.0, -G],
        "walls": [{"type": "box", "min": [0.0, 0.0, 0.0], "max": [1.6, 0.67, 0.4]}],
        "fluid_blocks": [{"min": [0.0, 0.0, 0.0], "max": [0.4, 0.67, 0.3], "hydrostatic": True}],
        "output": {"every": 1.0},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--threads", default="1,2")
    parser.add_argument("--steps", type=int, default=154)
    parser.add_argument("--worker", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        time_csph(csph_case(), args.worker)
        return
    print("| code | threads | particles (fluid) | steps | seconds | particle-steps/s, all | fluid only "
          "| force evaluations x particles / s |")
    print("|---|---|---|---|---|---|---|---|")
    for threads in (int(t) for t in args.threads.split(",")):
        ours = run_worker(__file__, "--worker", threads, args.steps)
        total, fluid = sum(ours["counts"].values()), ours["counts"]["fluid"]
        rate = total * ours["steps"] / ours["seconds"]
        fluid_rate = fluid * ours["steps"] / ours["seconds"]
        peer = DUALSPHYSICS.get(threads)
        if peer:
            p_total, p_fluid, p_steps, p_seconds = peer
            print(f"| DualSPHysics 5.4 (recorded) | {threads} | {p_total:,} ({p_fluid:,}) | {p_steps} | {p_seconds} "
                  f"| {p_total * p_steps / p_seconds:.3g} | {p_fluid * p_steps / p_seconds:.3g} "
                  f"| {p_total * p_steps / p_seconds:.3g} |")
        print(f"| csph | {threads} | {total:,} ({fluid:,}) | {ours['steps']} | {ours['seconds']:.1f} | {rate:.3g} "
              f"| {fluid_rate:.3g} | {2 * rate:.3g} |", flush=True)


if __name__ == "__main__":
    main()
