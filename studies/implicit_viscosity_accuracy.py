"""Accuracy of implicit solvent viscosity (time.viscosity: implicit) against the analytic references, at
fixed steps of k times the explicit viscous limit, beside the explicit run at its own adaptive step
(docs/accuracy-vs-cost.md, "Implicit solvent viscosity").

    python studies/implicit_viscosity_accuracy.py [--across 40] [--multiples 1,5,10,40]

- start-up Poiseuille (Morris et al. 1997): worst |u - u_exact| / u_max at t = 0.0225, 0.1125 and 1 s;
- start-up Oldroyd-B Poiseuille (Waters & King 1970; beta0 0.3, E 0.1, the overshoot case): worst error
  over the profile at t = 0.05, 0.1, 0.2, 0.5 s, every fluid row included;
- start-up Couette with the sliding plate (block wall with a motion): worst error at t = 0.05, 0.2, 1 s;
- Taylor-Green (Re 100), where the acoustic limit binds: decay rate of the kinetic energy against
  16 pi^2 nu over t in [0.1, 0.5] s, explicit and implicit at the same adaptive step.

A multiple whose step is above the implicit run's own limits is skipped (such a fixed step is refused); the
implicit run at its adaptive step closes each flow's rows. Prints a
markdown table; run from the repository's root, with NUMBA_NUM_THREADS=1 beside other work (about 3 min
at 40 across).
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from csph.analysis.references import (
    couette_startup,
    oldroyd_b_poiseuille_startup,
    poiseuille_startup,
    taylor_green_decay_rate,
)
from csph.case.derived import derive
from csph.case.loader import load_case
from csph.engine.simulation import Simulation
from csph.sph.kinds import FLUID

CASES = Path(__file__).resolve().parents[1] / "cases"
L, NU, F = 1e-3, 1e-6, 2e-4


def channel(case_file, across, extra):
    d0 = L / across
    return [f"particles.spacing={d0!r}", f"domain.max=[{12 * d0!r}, {L!r}]", f"fluid_blocks.0.max=[{12 * d0!r}, {L!r}]",
            *extra]


def couette_sets(across, extra):
    d0 = L / across
    top = L + 4 * d0
    return [f"particles.spacing={d0!r}", f"domain.max=[{12 * d0!r}, {top!r}]", f"walls.1.max=[{12 * d0!r}, {top!r}]",
            f"fluid_blocks.0.max=[{12 * d0!r}, {L!r}]", *extra]


def couette_exact(y, t, speed):
    return couette_startup(y, t, L, NU, speed)


def worst_error(case_file, sets, times, exact, scale):
    sim = Simulation(load_case(CASES / case_file, sets).case)
    worst = 0.0
    start = time.perf_counter()
    for t in times:
        sim.advance_to(t)
        fluid = sim.state.kind[: sim.state.n_owned] == FLUID
        y = sim.state.position[: sim.state.n_owned][fluid, 1]
        u = sim.state.velocity[: sim.state.n_owned][fluid, 0]
        worst = max(worst, float(np.abs(u - exact(y, t)).max()) / scale)
    solver = sim.system.viscous_solver
    per_solve = solver.total_iterations / solver.solves if solver is not None and solver.solves else None
    return worst, sim.step_count, time.perf_counter() - start, per_solve


def sweep(name, case_file, sets, times, exact, scale, multiples):
    base = derive(load_case(CASES / case_file, sets).case)
    rows = []
    err, steps, seconds, _ = worst_error(case_file, sets, times, exact, scale)
    rows.append((name, "explicit, adaptive", base.dt / base.dt_viscous, err, steps, seconds, None))
    implicit = derive(load_case(CASES / case_file, [*sets, "time.viscosity=implicit"]).case)
    for k in multiples:
        dt = k * base.dt_viscous
        if dt > implicit.dt_limit:
            continue
        err, steps, seconds, per_solve = worst_error(case_file, [*sets, "time.viscosity=implicit", f"time.step={dt!r}"],
                                                     times, exact, scale)
        rows.append((name, f"implicit, {k:g} x", k, err, steps, seconds, per_solve))
    # and at the step the implicit run chooses (the acoustic or a polymer limit)
    err, steps, seconds, per_solve = worst_error(case_file, [*sets, "time.viscosity=implicit"], times, exact, scale)
    rows.append((name, "implicit, adaptive", implicit.dt / base.dt_viscous, err, steps, seconds, per_solve))
    return rows


def taylor_green(across):
    rows = []
    rate = taylor_green_decay_rate(0.01, 1.0)
    for viscosity in ("explicit", "implicit"):
        sim = Simulation(load_case(CASES / "taylor_green.yaml", [f"particles.spacing={1.0 / across!r}",
                                                                 f"time.viscosity={viscosity}"]).case)
        energies = []
        start = time.perf_counter()
        for t in np.linspace(0.1, 0.5, 9):
            sim.advance_to(float(t))
            fluid = sim.state.kind == FLUID
            energies.append(0.5 * float((sim.state.mass[fluid, None] * sim.state.velocity[fluid] ** 2).sum()))
        fitted = -np.polyfit(np.linspace(0.1, 0.5, 9), np.log(energies), 1)[0]
        rows.append(("Taylor-Green, decay rate", f"{viscosity}, adaptive", sim.dt / sim.options.viscous_limit,
                     abs(fitted / (2 * rate) - 1), sim.step_count, time.perf_counter() - start, None))
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--across", type=int, default=40)
    parser.add_argument("--multiples", default="1,5,10,40")
    args = parser.parse_args()
    multiples = [float(x) for x in args.multiples.split(",")]
    n = args.across
    umax = F * L**2 / (8 * NU)
    rows = []
    rows += sweep(f"Poiseuille, {n} across", "poiseuille_newtonian.yaml", channel("poiseuille_newtonian.yaml", n, []),
                  (0.0225, 0.1125, 1.0), lambda y, t: poiseuille_startup(y, t, L, NU, F), umax, multiples)
    rows += sweep(f"Oldroyd-B Poiseuille, {n} across", "poiseuille_oldroyd_b.yaml",
                  channel("poiseuille_oldroyd_b.yaml", n, ["time.end=0.5"]), (0.05, 0.1, 0.2, 0.5),
                  lambda y, t: oldroyd_b_poiseuille_startup(y, t, L, NU, 0.3, 0.1, F), umax, multiples)
    rows += sweep(f"Couette, {n} across", "couette_moving_wall.yaml", couette_sets(n, []), (0.05, 0.2, 1.0),
                  lambda y, t: couette_exact(y, t, 2.5e-5), 2.5e-5, multiples)
    rows += taylor_green(50)
    print("| flow | viscosity, step | dt / explicit viscous limit | worst error | steps | seconds | iterations a solve |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, how, ratio, err, steps, seconds, per_solve in rows:
        its = "" if per_solve is None else f"{per_solve:.2g}"
        print(f"| {name} | {how} | {ratio:.3g} | {100 * err:.3g} % | {steps:,} | {seconds:.1f} | {its} |")


if __name__ == "__main__":
    main()
