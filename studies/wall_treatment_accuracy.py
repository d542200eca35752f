"""The wall treatments side by side (wall_particles.treatment: paper or mirror) on the references whose error the
wall sets, each with its wall-clock time (docs/accuracy-vs-cost.md, "Walls").

    python studies/wall_treatment_accuracy.py
        [--only poiseuille,oldroyd_b,couette,cylinder_array,spin_down,spin_down_square,dam_break]
        [--across 10,20,40,80] [--treatments paper,mirror] [--set FIELD=VALUE ...]
        [--cylinder-array-times 100,112.5,125]

- start-up Poiseuille (Morris et al. 1997), cases/poiseuille_newtonian.yaml at each --across: the error at
  t = 0.0225 s (where the wall sets it) and the worst of t = 0.0225, 0.1125 and 1 s, in % of u_max;
- start-up Oldroyd-B Poiseuille (Waters & King 1970; beta0 0.1, E 0.5, the overshoot case, CSPH) at the
  --across up to 40: the worst error over 20 times of the transient, every fluid row included;
- start-up Couette under the sliding block (cases/couette_moving_wall.yaml) at the --across up to 40: the worst
  error over the fluid at t = 0.05, 0.2 and 1 s against the exact series, in % of U;
- the periodic cylinder array (Sangani & Acrivos 1982) at the --across from 20 to 40 (or the coarsest given): the
  Darcy velocity's mean over t = 100 to 125 s;
- spin-down in a round container (Bessel series), rings at 10 and 20, and the square lattice cut to the circle at
  20 across (spin_down_square): the worst |u_theta - series| / (Omega R);
- the dam break (Martin & Moyce 1952) at a / 20: the front's largest error at T < 3, with the experiment's time
  origin fitted.

Prints a markdown table; run from the repository's root with NUMBA_NUM_THREADS=1 beside other work (about 10
minutes with 80 across).
"""

from __future__ import annotations

import argparse
import functools
import time
from pathlib import Path

import numpy as np

from csph.analysis.references import (
    couette_startup,
    cylinder_array_darcy_velocity,
    fitted_time_origin,
    oldroyd_b_poiseuille_startup,
    poiseuille_startup,
    spin_down_velocity,
    surge_front,
    surge_front_data,
)
from csph.case.loader import load_case
from csph.engine.simulation import Simulation
from csph.sph.kinds import FLUID

CASES = Path(__file__).resolve().parents[1] / "cases"
L, NU, F = 1e-3, 1e-6, 2e-4


# the --set overrides, applied to every run after the reference's own
EXTRA_SETS: list[str] = []


def simulation(case_file, treatment, *sets):
    return Simulation(load_case(CASES / case_file, [*sets, f"wall_particles.treatment={treatment}", *EXTRA_SETS]).case)


def channel_sets(across):
    d0 = L / across
    return [f"particles.spacing={d0!r}", f"domain.max=[{12 * d0!r}, {L!r}]", f"fluid_blocks.0.max=[{12 * d0!r}, {L!r}]"]


def poiseuille(treatment, across):
    sim = simulation("poiseuille_newtonian.yaml", treatment, *channel_sets(across))
    umax = F * L**2 / (8 * NU)
    errors = []
    for t in (0.0225, 0.1125, 1.0):
        sim.advance_to(t)
        s = sim.state
        fluid = s.kind == FLUID
        errors.append(np.abs(s.velocity[fluid, 0] - poiseuille_startup(s.position[fluid, 1], t, L, NU, F)).max() / umax)
    return f"{100 * errors[0]:.3f} % at 0.0225 s, {100 * max(errors):.3f} % worst", sim


def oldroyd_b(treatment, across, beta0=0.1, elasticity=0.5):
    lam = elasticity * L**2 / NU
    sim = simulation("poiseuille_oldroyd_b.yaml", treatment, *channel_sets(across), f"fluid.solvent_ratio={beta0}",
                     f"fluid.modes.0.relaxation_time={lam}", "scheme.gradient=csph")
    umax = F * L**2 / (8 * NU)
    t_end = max(1.0, 4 * lam)
    worst = 0.0
    for t in np.linspace(t_end / 20, t_end, 20):
        sim.advance_to(t)
        s = sim.state
        fluid = s.kind == FLUID
        exact = oldroyd_b_poiseuille_startup(s.position[fluid, 1], t, L, NU, beta0, lam, F)
        worst = max(worst, np.abs(s.velocity[fluid, 0] - exact).max() / umax)
    return f"{100 * worst:.2f} %", sim


def couette(treatment, across):
    """Start-up Couette under the block sliding at U (cases/couette_moving_wall.yaml): the worst error over the
    fluid at t = 0.05, 0.2 and 1 s against the exact series, in % of U."""
    d0 = L / across
    top = L + 4 * d0
    sim = simulation("couette_moving_wall.yaml", treatment, f"particles.spacing={d0!r}",
                     f"domain.max=[{12 * d0!r}, {top!r}]", f"walls.1.max=[{12 * d0!r}, {top!r}]",
                     f"fluid_blocks.0.max=[{12 * d0!r}, {L!r}]")
    speed = sim.case.walls[1].motion.velocity[0]
    worst = 0.0
    for t in (0.05, 0.2, 1.0):
        sim.advance_to(t)
        s = sim.state
        fluid = s.kind == FLUID
        y = s.position[fluid, 1]
        exact = couette_startup(y, t, L, NU, speed)
        worst = max(worst, np.abs(s.velocity[fluid, 0] - exact).max() / speed)
    return f"{100 * worst:.2f} %", sim


# the particles' arrangement around the cylinder settles in about 100 s at 40 across: the Darcy velocity's
# mean over these times (cases/cylinder_array.yaml), unless --cylinder-array-times gives others
CYLINDER_ARRAY_TIMES = (100.0, 112.5, 125.0)


def cylinder_array(treatment, across, times=CYLINDER_ARRAY_TIMES):
    sim = simulation("cylinder_array.yaml", treatment, f"particles.spacing={0.1 / across!r}")
    darcy = []
    for t in times:
        sim.advance_to(t)
        s = sim.state
        fluid = s.kind == FLUID
        darcy.append((s.mass[fluid] / s.density[fluid] * s.velocity[fluid, 0]).sum() / 0.1**2)
    return f"{100 * (np.mean(darcy) / cylinder_array_darcy_velocity(5e-5, 1e-4, 0.1, 0.02) - 1):+.2f} %", sim


def spin_down(treatment, rings, *sets):
    sim = simulation("spin_down.yaml", treatment, f"particles.spacing={1.0 / rings!r}", *sets)
    worst = 0.0
    for t in (0.1, 0.2, 0.4, 0.8):
        sim.advance_to(t)
        s = sim.state
        fluid = s.kind == FLUID
        x, u = s.position[fluid], s.velocity[fluid]
        r = np.sqrt((x**2).sum(axis=1))
        u_theta = (x[:, 0] * u[:, 1] - x[:, 1] * u[:, 0]) / np.maximum(r, 1e-12)
        worst = max(worst, np.abs(u_theta - spin_down_velocity(r, t, 1.0, 1.0, 0.1)).max())
    return f"{100 * worst:.2f} %", sim


def spin_down_square(treatment, across):
    return spin_down(treatment, across, "fluid_blocks.0.lattice=cartesian")


def dam_break(treatment, across):
    a = 0.05715
    sim = simulation("dam_break.yaml", treatment, f"particles.spacing={a / across!r}")
    scale = np.sqrt(2 * 9.81 / a)
    curve = []
    for T in np.arange(0.05, 3.01, 0.05):
        sim.advance_to(T / scale)
        curve.append((T, surge_front(sim.state.position, sim.state.kind, a / across) / a))
    curve = np.asarray(curve)
    data = surge_front_data()["MM_a2.25in"]
    worst, shift, _ = fitted_time_origin(curve, data[data[:, 0] < 3], np.arange(0.0, 0.4001, 0.005))
    return f"{100 * worst:.2f} % (time origin +{shift:.3f})", sim


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", default="poiseuille,oldroyd_b,couette,cylinder_array,spin_down,spin_down_square,"
                                          "dam_break")
    parser.add_argument("--across", default="10,20,40,80")
    parser.add_argument("--treatments", default="paper,mirror")
    parser.add_argument("--cylinder-array-times", default=",".join(f"{t:g}" for t in CYLINDER_ARRAY_TIMES),
                        help="the times the cylinder array's Darcy velocity is averaged over [s]")
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                        help="a case override for every run, as csph run's --set")
    args = parser.parse_args()
    EXTRA_SETS.extend(args.set)
    times = tuple(float(t) for t in args.cylinder_array_times.split(","))
    across = [int(a) for a in args.across.split(",")]
    runs = {"poiseuille": (poiseuille, across), "oldroyd_b": (oldroyd_b, [a for a in across if a <= 40]),
            "couette": (couette, [a for a in across if a <= 40]),
            "cylinder_array": (functools.partial(cylinder_array, times=times),
                               [a for a in across if 20 <= a <= 40] or [min(across)]),
            "spin_down": (spin_down, [10, 20]),
            "spin_down_square": (spin_down_square, [20]),
            "dam_break": (dam_break, [20])}
    print("| reference | resolution | treatment | error | steps | seconds | ms per step |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name in args.only.split(","):
        function, resolutions = runs[name]
        for resolution in resolutions:
            for treatment in args.treatments.split(","):
                start = time.perf_counter()
                figure, sim = function(treatment, resolution)
                seconds = time.perf_counter() - start
                print(f"| {name.replace('_', ' ')} | {resolution} | {treatment} | {figure} | {sim.step_count} | "
                      f"{seconds:.1f} | {1e3 * seconds / max(sim.step_count, 1):.2f} |", flush=True)


if __name__ == "__main__":
    main()
