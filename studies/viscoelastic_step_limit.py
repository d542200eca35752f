"""The viscoelastic step limit (csph.case.derived.elastic_limit and the solvent's viscous limit) against
the exact bound of the linearised modal problem (csph.case.modal), and on the start-up Oldroyd-B channel
(docs/stability.md, "The viscoelastic step limit").

    python studies/viscoelastic_step_limit.py --grid       # dimensionless grid: limit / exact bound (40 s)
    python studies/viscoelastic_step_limit.py --cases      # the cases' limits, bound, spectral radii (5 s)
    python studies/viscoelastic_step_limit.py --channel 1,1.5,2,2.5,3,4 [--set KEY=VALUE ...]
        # Oldroyd-B channel at 20 across (beta0 0.3, lambda nu / L^2 = 0.1, CSPH) at fixed steps of these
        # multiples of the derived limit; the check that refuses such a step is bypassed (seconds a run)

Run from the repository's root with NUMBA_NUM_THREADS=1 beside other work.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from csph.case.derived import derive, mode_parameters, solvent_kinematic_viscosity
from csph.case.loader import load_case
from csph.case.modal import largest_stable_step, spectral_radius

CASES = Path(__file__).resolve().parents[1] / "cases"
INTEGRATORS = ("predictor_corrector", "extrapolated_midpoint")
SHIPPED = [
    ("two_inlet.yaml", []),
    ("two_inlet.yaml", ["particles.spacing=1e-3"]),
    ("poiseuille_xpp.yaml", []),
    ("poiseuille_oldroyd_b.yaml", []),
    ("jet_coiling_xpp.yaml", []),
    ("cylinder_channel_oldroyd_b.yaml", []),
    ("poiseuille_oldroyd_b.yaml", ["fluid.solvent_ratio=0.01", "fluid.modes.0.relaxation_time=1"]),
    ("poiseuille_oldroyd_b.yaml", ["fluid.solvent_ratio=0.001", "fluid.modes.0.relaxation_time=1"]),
    ("poiseuille_oldroyd_b.yaml", ["fluid.modes.0.relaxation_time=1e-4"]),
]


def grid():
    """nu_s K_max = 1 and K_max = 1: the solvent's predictor-corrector bound is dt = 2; 1/lambda = B and
    c_e^2 K_max = E (units of (nu_s K_max)^2)."""
    for integrator in INTEGRATORS:
        s = 1.0 if integrator == "predictor_corrector" else 1.0 / 3.0
        rows = []
        for b in np.logspace(-4, 1, 11):
            for e in np.logspace(-4, 4, 17):
                exact = largest_stable_step(1.0, 1.0, [e], [1.0 / b], integrator, samples=401, iterations=40)
                limits = {"viscous": 2.0 * s, "relaxation": 0.25 * s / b,
                          "elastic": ((4.0 * (1.0 + b) / e**2) ** (1 / 3) if s == 1.0 else 0.7 / np.sqrt(e))}
                name = min(limits, key=limits.get)
                rows.append((limits[name] / exact, name))
        ratios = np.array([r for r, _ in rows])
        elastic = np.array([r for r, n in rows if n == "elastic"])
        print(f"{integrator}: {len(rows)} points, limit / exact bound at most {ratios.max():.4f}; "
              f"where the elastic limit binds ({len(elastic)}) {elastic.min():.3f} to {elastic.max():.3f}")


def cases():
    print("| case | integrator | viscous | relaxation | elastic [s] | binds | exact bound [s] | limit / bound "
          "| radius at 0.9 / 1.1 bound | at 1.1 limit |")
    for case_file, sets in SHIPPED:
        for integrator in INTEGRATORS:
            case = load_case(CASES / case_file, sets + [f"time.integrator={integrator}"]).case
            d = derive(case)
            rows = mode_parameters(case.fluid)
            k = 2.0 / (case.time.viscous_factor * d.h**2)
            args = (k, solvent_kinematic_viscosity(case.fluid), list(rows[:, 0] / case.fluid.density),
                    list(rows[:, 1]))
            bound = largest_stable_step(*args, integrator)
            limits = {n: v for n, v in d.limits.items() if n in ("viscous", "relaxation", "elastic")}
            name = min(limits, key=limits.get)
            r = [spectral_radius(m, *args, integrator) for m in (0.9 * bound, 1.1 * bound, 1.1 * limits[name])]
            print(f"| {case_file} {' '.join(sets)} | {integrator} | {d.dt_viscous:.4g} | {d.dt_relaxation:.4g} | "
                  f"{d.dt_elastic:.4g} | {name} | {bound:.4g} | {limits[name] / bound:.3f} | {r[0]:.6f} / {r[1]:.4f} "
                  f"| {r[2]:.4f} |")


def channel(multiples, sets):
    from csph.analysis.references import oldroyd_b_poiseuille_startup
    from csph.engine.guard import BlowUp
    from csph.engine.simulation import Simulation

    L, nu, F, beta0, lam, d0 = 1e-3, 1e-6, 2e-4, 0.3, 0.1, 5e-5
    base = [f"particles.spacing={d0}", f"domain.max=[{12 * d0!r}, {L!r}]", f"fluid_blocks.0.max=[{12 * d0!r}, {L!r}]",
            f"fluid.solvent_ratio={beta0}", f"fluid.modes.0.relaxation_time={lam}", "scheme.gradient=csph"]
    for m in multiples:
        case = load_case(CASES / "poiseuille_oldroyd_b.yaml", base + list(sets)).case
        beta, tau = case.fluid.solvent_ratio, case.fluid.modes[0].relaxation_time
        d = derive(case)
        case = case.model_copy(update={"time": case.time.model_copy(update={"step": m * d.dt_limit})})
        sim = Simulation(case)
        worst, t_end = 0.0, max(1.0, 4 * tau)
        try:
            for t in np.linspace(t_end / 20, t_end, 20):
                sim.advance_to(t)
                fluid = sim.state.kind == 0
                u, y = sim.state.velocity[fluid, 0], sim.state.position[fluid, 1]
                exact = oldroyd_b_poiseuille_startup(y, t, L, nu, beta, tau, F)
                worst = max(worst, np.abs(u - exact).max() / (F * L**2 / (8 * nu)))
            out = f"bounded, {sim.step_count} steps, worst {100 * worst:.3f} % of u_max"
        except BlowUp as exc:
            out = f"stopped at step {sim.step_count}: {str(exc).splitlines()[0][:120]}"
        print(f"{m} x the {d.dt_binding} limit ({m * d.dt_limit:.4g} s): {out}", flush=True)


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--grid", action="store_true")
    p.add_argument("--cases", action="store_true")
    p.add_argument("--channel", type=lambda s: [float(x) for x in s.split(",")])
    p.add_argument("--set", action="append", default=[])
    a = p.parse_args()
    if a.grid:
        grid()
    if a.cases:
        cases()
    if a.channel:
        channel(a.channel, a.set)
