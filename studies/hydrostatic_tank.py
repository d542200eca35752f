"""The hydrostatic tank's figures (docs/validation.md, "Hydrostatic tank"): cases/hydrostatic.yaml at each spacing,
run to --end, its pressure against the weakly compressible column's exact pressure and the incompressible one.

    python studies/hydrostatic_tank.py [--spacing 0.04,0.02] [--end 10] [--set KEY=VALUE ...]
    python studies/hydrostatic_tank.py --spacing 0.02 --set wall_particles.treatment=mirror
    python studies/hydrostatic_tank.py --lattice-sum

Per spacing, at --end, in % of rho0 g H (H the depth of the rows the lattice fills), against the column's exact
p = rho0 c^2 (exp(g depth / c^2) - 1) (tests/test_validation.py's hydrostatic_pressure): the largest error and the
height of the particle that has it, the top row's mean error; more than 2h below the surface the largest error,
the range and the mean of the signed error; each row's mean error, from the floor up; the largest error against
rho0 g (H - z). Also the largest speed over the run (sampled every --every seconds) and when, the largest speed at
--end, the share of the fluid particles that have moved more than 0.1 d0 and the largest displacement, in d0.
--lattice-sum prints sum_j V_j (x_j - x_i) (x) grad W_ij on the square lattice at h = 1.5 d0 and 2 d0: the factor
by which the plain SPH gradient of a linear field is the field's.
About 20 s at d0 0.04 and a few minutes at 0.02 on one core beside other work.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from csph.case.loader import load_case
from csph.engine.simulation import Simulation
from csph.physics.kernels import kernel_factor, kernel_gradient_factor
from csph.sph.kinds import FLUID

CASE = Path(__file__).resolve().parents[1] / "cases" / "hydrostatic.yaml"


def lattice_sum(ratio: float) -> np.ndarray:
    """sum_j V_j (x_j - x_i) (x) grad_i W_ij over a full square lattice of unit spacing at h = ratio."""
    w0 = kernel_factor(2, ratio)
    total = np.zeros((2, 2))
    for i in range(-6, 7):
        for j in range(-6, 7):
            x = np.array([i, j], dtype=float)  # x_j - x_i; grad_i W_ij = (x_i - x_j) F(r)
            r = float(np.hypot(i, j))
            if 0 < r < 2 * ratio:
                total += np.outer(x, -x * kernel_gradient_factor(r, ratio, w0))
    return total


def tank(spacing: float, end: float, every: float, sets: list[str]) -> dict:
    case = load_case(CASE, [f"particles.spacing={spacing!r}", *sets]).case
    sim = Simulation(case)
    g, rho0 = abs(case.body_force[-1]), case.fluid.density
    c, h = case.equation_of_state.sound_speed, case.particles.smoothing_ratio * spacing
    s = sim.state
    fluid = s.kind == FLUID
    start = dict(zip(s.id[fluid], s.position[fluid]))
    H = s.position[fluid, 1].max() + 0.5 * spacing  # the top of the cells the lattice fills
    rows = round(H / spacing)
    fastest, when = 0.0, 0.0
    for k in range(1, round(end / every) + 1):
        sim.advance_to(k * every)
        s = sim.state
        fluid = s.kind == FLUID
        speed = float(np.linalg.norm(s.velocity[fluid], axis=1).max())
        if speed > fastest:
            fastest, when = speed, float(sim.time)
    z, p = s.position[fluid, 1], s.pressure[fluid]
    scale = rho0 * g * H
    signed = (p - rho0 * c * c * np.expm1(g * (H - z) / (c * c))) / scale
    incompressible = np.abs(p - rho0 * g * (H - z)) / scale
    below = z < H - 2 * h
    top = z > H - spacing
    moved = np.array([np.linalg.norm(x - start[i]) for i, x in zip(s.id[fluid], s.position[fluid])]) / spacing
    worst = int(np.argmax(np.abs(signed)))
    row = np.floor(z / spacing).astype(int)  # the lattice row a particle lies in now
    row_means = [float(signed[row == k].mean()) for k in np.unique(row)]  # from the floor up
    return {
        "spacing": spacing, "rows": rows, "H": H, "t": float(sim.time),
        "largest_error_%": 100 * float(np.abs(signed).max()), "largest_error_at_height": float(z[worst]),
        "top_row_mean_error_%": 100 * float(signed[top].mean()),
        "below_2h_largest_error_%": 100 * float(np.abs(signed[below]).max()),
        "below_2h_signed_error_range_%": [100 * float(signed[below].min()), 100 * float(signed[below].max())],
        "below_2h_mean_error_%": 100 * float(signed[below].mean()),
        "row_mean_errors_%": [round(100 * m, 3) for m in row_means],
        "incompressible_largest_error_%": 100 * float(incompressible.max()),
        "largest_speed": fastest, "largest_speed_at": when,
        "speed_at_end": float(np.linalg.norm(s.velocity[fluid], axis=1).max()),
        "moved_over_0.1_d0_share": float((moved > 0.1).mean()), "largest_displacement_d0": float(moved.max()),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spacing", default="0.04,0.02", help="particle spacings d0 [m], comma-separated")
    ap.add_argument("--end", type=float, default=10.0)
    ap.add_argument("--every", type=float, default=0.5, help="how often the largest speed is sampled [s]")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a further case override")
    ap.add_argument("--lattice-sum", action="store_true", help="print the lattice sums only")
    args = ap.parse_args()
    if args.lattice_sum:
        for ratio in (1.5, 2.0):
            print(f"h = {ratio} d0: sum = {lattice_sum(ratio)[0, 0]:.6f} I")
        return
    for spacing in (float(d) for d in args.spacing.split(",")):
        print(json.dumps(tank(spacing, args.end, args.every, args.set)), flush=True)


if __name__ == "__main__":
    main()
