"""`csph bench`: throughput of the step loop on a 3D box of fluid with walls.

Particle-steps per second count every particle, fluid and wall, times the steps of the
timed loop (compilation and set-up excluded), as PySPH and DualSPHysics report theirs.
Each step evaluates the right-hand side twice (predictor-corrector).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np

from csph.case.schema import Case
from csph.sph.kinds import FLUID


# one XPP mode with the paper's jet parameters (beta0 = 0.3, r = 0.8, alpha = 0.1, lambda0b = 0.01 s)
XPP_FLUID = dict(model="xpp", solvent_ratio=0.3,
                 modes=[dict(relaxation_time=0.01, share=1.0, stretch_ratio=0.8, arms=2, anisotropy=0.1)])


def bench_case(particles: int, model: str = "newtonian", gradient: str = "tsph", precision: str = "float64",
               polymer_stress_form: str = "direct", viscous_form: str = "morris",
               integrator: str = "predictor_corrector") -> Case:
    """A closed 3D box, fluid at rest with hydrostatic pressure filling its lower 80%, h = 1.3 d0;
    Newtonian or one XPP mode, with the plain (tsph) or a corrected (kgc, csph) gradient, in double or
    single precision, with the direct or the log-conformation polymer update and the solvent viscosity
    in the morris, stress or split form, advanced by the predictor-corrector or the extrapolated midpoint."""
    # fluid block n x n x 0.8 n cells; choose n so that the fluid has about `particles` particles
    n = max(6, round((particles / 0.8) ** (1 / 3)))
    d0 = 1.0 / n
    return Case.model_validate(dict(
        name="bench", dimension=3,
        particles=dict(spacing=d0, smoothing_ratio=1.3),
        fluid=dict(density=1000.0, kinematic_viscosity=1e-6, **(XPP_FLUID if model == "xpp" else {})),
        equation_of_state=dict(form="tait", sound_speed=30.0),
        scheme=dict(gradient=gradient, precision=precision, viscous_form=viscous_form,
                    **({"polymer_stress_form": polymer_stress_form} if model == "xpp" else {}),
                    density_diffusion=dict(form="molteni_colagrossi", coefficient=0.1),
                    artificial_viscosity=dict(coefficient=0.1, alpha=0.2)),
        time=dict(end=1.0, integrator=integrator), body_force=[0.0, 0.0, -9.81],
        walls=[dict(type="box", min=[0, 0, 0], max=[1.0, 1.0, 1.0])],
        fluid_blocks=[dict(min=[0, 0, 0], max=[1.0, 1.0, 0.8 * n * d0], hydrostatic=True)],
        output=dict(every=1.0),
    ))


def _measure(particles: int, steps: int, model: str = "newtonian", gradient: str = "tsph",
             precision: str = "float64", viscous_form: str = "morris", integrator: str = "predictor_corrector") -> dict:
    """Run in this process (its thread count fixed by NUMBA_NUM_THREADS)."""
    t0 = time.perf_counter()
    from csph.engine.simulation import Simulation

    case = bench_case(particles, model, gradient, precision, viscous_form=viscous_form, integrator=integrator)
    sim = Simulation(case)
    sim.step()  # everything compiled and warm
    setup = time.perf_counter() - t0
    evaluations = sim.system.evaluations
    t1 = time.perf_counter()
    for _ in range(steps):
        sim.step()
    loop = time.perf_counter() - t1
    evaluations = sim.system.evaluations - evaluations
    nl = sim.system.neighbours
    # one neighbour-list rebuild (sort by cell, count, fill): the fluid here is at rest, so the timed
    # loop rebuilds rarely; a flowing case rebuilds every few steps (see neighbour_builds in a run)
    st = sim.state
    t2 = time.perf_counter()
    rebuilds = 3
    for _ in range(rebuilds):
        st.permute(nl.spatial_order(st.position, st.kind, st.n_owned))
        nl.build(st.position, st.kind, st.n_owned)
    rebuild = (time.perf_counter() - t2) / rebuilds
    return dict(_loop_figures(sim, steps, loop, setup, evaluations), neighbour_builds=nl.builds - rebuilds,
                rebuild_seconds=rebuild)


def _loop_figures(sim, steps: int, loop: float, setup: float, evaluations: int) -> dict:
    """The bench's figures of a timed loop of `steps` steps that took `loop` seconds."""
    import numba

    n = sim.particle_count
    nl = sim.system.neighbours
    # fluid rows list every neighbour; wall rows only their fluid ones (csph.sph.neighbours)
    fluid_rows = np.flatnonzero(sim.state.kind[:sim.state.n_owned] == FLUID)
    fluid_neighbours = float(np.mean(nl.start[fluid_rows + 1] - nl.start[fluid_rows])) if len(fluid_rows) else 0.0
    return {
        "threads": numba.get_num_threads(),
        "particles": n,
        "fluid": sim.scene.counts["fluid"],
        "steps": steps,
        "loop_seconds": loop,
        "particle_steps_per_second": n * steps / loop,
        "neighbours_per_fluid_particle": fluid_neighbours,
        "bytes_per_particle": (sim.state.nbytes() + nl.nbytes()) / n,
        "startup_seconds": setup,
        "integrator": sim.case.time.integrator,
        "evaluations_per_step": evaluations / steps,
        "evaluation_seconds": loop / evaluations,
    }


def _measure_interleaved(particles: int, steps: int, variants, rounds: int = 3) -> list[dict]:
    """Several variants (model, gradient[, precision[, polymer_stress_form[, viscous_form[, integrator]]]]) in this
    process: each
    timed loop of `steps` steps is run `rounds` times, the variants taking turns, and the fastest round
    of each counts."""
    from csph.engine.simulation import Simulation

    sims, startup = [], []
    for variant in variants:
        t0 = time.perf_counter()
        sim = Simulation(bench_case(particles, *variant))
        sim.step()
        startup.append(time.perf_counter() - t0)
        sims.append(sim)
    best = [float("inf")] * len(sims)
    evaluations = [0] * len(sims)
    for _ in range(rounds):
        for k, sim in enumerate(sims):
            before = sim.system.evaluations
            t1 = time.perf_counter()
            for _ in range(steps):
                sim.step()
            best[k] = min(best[k], time.perf_counter() - t1)
            evaluations[k] = sim.system.evaluations - before
    return [dict(_loop_figures(sim, steps, loop, setup, count), model=variant[0], gradient=variant[1],
                 precision=sim.case.scheme.precision, polymer_stress_form=sim.case.scheme.polymer_stress_form,
                 viscous_form=sim.case.scheme.viscous_form, rounds=rounds)
            for variant, sim, loop, setup, count in zip(variants, sims, best, startup, evaluations)]


def main(particles: int = 100_000, threads: list[int] | None = None, steps: int = 20, model: str = "newtonian",
         gradient: str = "tsph", precision: str = "float64", viscous_form: str = "morris",
         integrator: str = "predictor_corrector") -> list[dict]:
    """Measure each thread count in a fresh process: cold start (compile) and warm start (cache)."""
    from rich.console import Console
    from rich.table import Table

    import tempfile

    threads = threads or [1, 2]
    results = []
    with tempfile.TemporaryDirectory() as cache:
        # cold start: an empty numba cache, so every kernel compiles
        env = dict(os.environ, NUMBA_NUM_THREADS=str(threads[0]), NUMBA_CACHE_DIR=cache)
        code = f"import json, csph.bench as b; print(json.dumps(b._measure({particles}, 1, {model!r}, {gradient!r}, {precision!r}, {viscous_form!r}, {integrator!r})))"
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
        cold = json.loads(out.stdout.strip().splitlines()[-1])["startup_seconds"]
    for k, nt in enumerate(threads):
        env = dict(os.environ, NUMBA_NUM_THREADS=str(nt))
        code = f"import json, csph.bench as b; print(json.dumps(b._measure({particles}, {steps}, {model!r}, {gradient!r}, {precision!r}, {viscous_form!r}, {integrator!r})))"
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
        results.append(json.loads(out.stdout.strip().splitlines()[-1]))
    label = ("Newtonian" if model == "newtonian" else "XPP (1 mode)") + " " + gradient.upper() + f", {viscous_form} viscosity"
    table = Table(title=f"csph bench: 3D box with walls, {label}, h = 1.3 d0, {precision}, {integrator}, "
                        f"{steps} steps")
    for col in ("threads", "particles (fluid)", "particle-steps/s", "per thread", "neighbours/fluid particle",
                "bytes/particle", "rebuild / evaluation", "start-up s"):
        table.add_column(col, justify="right")
    for r in results:
        table.add_row(str(r["threads"]), f"{r['particles']} ({r['fluid']})", f"{r['particle_steps_per_second']:.3g}",
                      f"{r['particle_steps_per_second'] / r['threads']:.3g}", f"{r['neighbours_per_fluid_particle']:.1f}",
                      f"{r['bytes_per_particle']:.0f}",
                      f"{r['rebuild_seconds'] * 1e3:.0f} / {r['evaluation_seconds'] * 1e3:.0f} ms",
                      f"{r['startup_seconds']:.1f}")
    Console().print(table)
    print(f"start-up (set-up, compilation or cache load, first step): cold {cold:.1f} s with an empty numba "
          f"cache; the table's figures are warm (cache loaded). A step is {results[0]['evaluations_per_step']:.0f} "
          f"evaluation(s); a neighbour-list "
          f"rebuild (sort by cell and search) comes every few steps in a flowing case, rarely in this resting box")
    for r in results:
        r["cold_startup_seconds"] = cold
    from csph.estimate import record_bench, scheme_of

    modes = 1 if model == "xpp" else 0
    try:
        where = record_bench(results, scheme_of(model, gradient, integrator, modes, "direct", precision, viscous_form))
        print(f"recorded in {where}: csph validate estimates run times on this machine from it")
    except OSError as e:
        print(f"not recorded ({e.strerror}: {e.filename}): csph validate goes on estimating run times from a "
              f"conservative figure")
    print(json.dumps(results))
    return results


def table1_case(gradient: str, integrator: str = "predictor_corrector") -> Case:
    """The paper's Table 1 case: the 3D stretching drop (radius 0.5 m, d0 = 0.0167 m, about 113,000 particles)
    with a divergence-free linear field (u = -100 x, v = -100 y, w = 200 z; the paper's printed field is not
    divergence-free), fixed steps of 1e-5 s. c = 540 m/s makes that step stable (0.25 h / c >= 1e-5); Fickian
    shifting keeps CSPH stable in 3D (docs/validation.md)."""
    return Case.model_validate(dict(
        name="table1_drop", dimension=3,
        particles=dict(spacing=0.0167, smoothing_ratio=1.3),
        fluid=dict(density=1000.0, kinematic_viscosity=1e-6),
        equation_of_state=dict(form="linear", sound_speed=540.0),
        scheme=dict(gradient=gradient, density_diffusion=dict(form="delta_sph", coefficient=0.1),
                    artificial_viscosity=dict(coefficient=0.0), particle_shifting=dict(form="fickian")),
        time=dict(end=0.01, step=1e-5, integrator=integrator),
        domain=dict(min=[-0.8, -0.8, -2.0], max=[0.8, 0.8, 2.0]),
        fluid_blocks=[dict(type="ellipsoid", min=[-0.5] * 3, max=[0.5] * 3, drop_pressure=True,
                           velocity=dict(type="linear", origin=[0.0] * 3,
                                         gradient=[[-100.0, 0, 0], [0, -100.0, 0], [0, 0, 200.0]]))],
        output=dict(every=0.01),
    ))


def _measure_table1(gradient: str, steps: int, integrator: str = "predictor_corrector") -> dict:
    import numba

    from csph.engine.simulation import Simulation

    sim = Simulation(table1_case(gradient, integrator))
    sim.step()
    t1 = time.perf_counter()
    for _ in range(steps):
        sim.step()
    per_step = (time.perf_counter() - t1) / steps
    return {"threads": numba.get_num_threads(), "gradient": gradient, "integrator": integrator,
            "particles": sim.particle_count,
            "seconds_per_step": per_step, "neighbour_builds": sim.system.neighbours.builds}


PAPER_TABLE1_SECONDS = 2430.0  # CSPH, 1,000 steps, 5 CPUs (the paper's Table 1)
# a recorded reference speed of the suite's Newtonian TSPH on the bench box (predictor-corrector, Morris
# viscosity) on the 2-core development machine, idle [particle-steps/s by thread count]
REFERENCE_TSPH_SPEED = {1: 9.74e5, 2: 1.79e6}
INTEGRATOR_LABELS = {"predictor_corrector": "PC", "extrapolated_midpoint": "EM"}


def suite(threads: list[int] | None = None, steps: int = 10, particles: int = 100_000, table1_steps: int = 20):
    """Newtonian TSPH, Newtonian CSPH and XPP CSPH on the bench box, and the paper's Table 1 drop (TSPH and
    CSPH), each thread count in a fresh warm process; ratios are to Newtonian TSPH at the same thread count."""
    from rich.console import Console
    from rich.table import Table

    threads = threads or [1, 2]

    def run(code: str, nt: int) -> dict:
        env = dict(os.environ, NUMBA_NUM_THREADS=str(nt))
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
        return json.loads(out.stdout.strip().splitlines()[-1])

    # the split viscosity (for free surfaces at low Re) needs the velocity gradient, so it loses the fused loop
    # the extrapolated midpoint evaluates once a step (csph.engine.integrator)
    variants = [("newtonian", "tsph"), ("newtonian", "tsph", "float64", "direct", "morris", "extrapolated_midpoint"),
                ("newtonian", "tsph", "float64", "direct", "split"), ("newtonian", "csph"), ("xpp", "csph")]
    labels = [(v[0], v[1], v[4] if len(v) > 4 else "morris", v[5] if len(v) > 5 else "predictor_corrector")
              for v in variants]
    box = {}
    for nt in threads:
        # the variants side by side in one process, their timed loops interleaved, so that the machine's
        # drift does not enter the ratios
        code = (f"import json, csph.bench as b; "
                f"print(json.dumps(b._measure_interleaved({particles}, {steps}, {variants!r})))")
        for r in run(code, nt):
            box[(r["model"], r["gradient"], r["viscous_form"], r["integrator"], nt)] = r
    box = {k: box[k] for k in sorted(box, key=lambda k: (labels.index(k[:4]), k[4]))}
    drops = {}
    for gradient, integrator in (("tsph", "predictor_corrector"), ("csph", "predictor_corrector"),
                                 ("csph", "extrapolated_midpoint")):
        for nt in threads:
            code = (f"import json, csph.bench as b; "
                    f"print(json.dumps(b._measure_table1({gradient!r}, {table1_steps}, {integrator!r})))")
            drops[(gradient, integrator, nt)] = run(code, nt)
    table = Table(title=f"csph bench --suite: 3D box with walls ({particles} fluid), best of 3 interleaved "
                        f"rounds of {steps} steps")
    for col in ("model", "gradient", "viscosity", "integrator", "threads", "particle-steps/s", "of Newtonian TSPH",
                "evaluation ms", "bytes/particle"):
        table.add_column(col, justify="right")
    for (model, gradient, viscous, integrator, nt), r in box.items():
        base = box[("newtonian", "tsph", "morris", "predictor_corrector", nt)]["particle_steps_per_second"]
        table.add_row(model, gradient, viscous, INTEGRATOR_LABELS[integrator], str(nt),
                      f"{r['particle_steps_per_second']:.3g}", f"{r['particle_steps_per_second'] / base:.0%}",
                      f"{r['evaluation_seconds'] * 1e3:.0f}", f"{r['bytes_per_particle']:.0f}")
    Console().print(table)
    t1 = Table(title=f"paper Table 1: 3D drop, dt = 1e-5 s, {table1_steps} timed steps scaled to 1,000")
    for col in ("gradient", "integrator", "threads", "particles", "s per step", "1,000 steps s",
                "paper (CSPH, 5 CPUs) s"):
        t1.add_column(col, justify="right")
    for (gradient, integrator, nt), r in drops.items():
        t1.add_row(gradient, INTEGRATOR_LABELS[integrator], str(nt), str(r["particles"]), f"{r['seconds_per_step']:.3f}",
                   f"{1000 * r['seconds_per_step']:.0f}", f"{PAPER_TABLE1_SECONDS:.0f}")
    Console().print(t1)
    print("reference: Newtonian TSPH (predictor-corrector) on the bench box, recorded on the 2-core development "
          "machine, idle: "
          + ", ".join(f"{v:.3g} particle-steps/s on {nt} thread(s)" for nt, v in REFERENCE_TSPH_SPEED.items()))
    from csph.estimate import record_bench, scheme_of

    try:
        for label in dict.fromkeys(k[:4] for k in box):
            model, gradient, viscous, integrator = label
            rows = [r for k, r in box.items() if k[:4] == label]
            where = record_bench(rows, scheme_of(model, gradient, integrator, 1 if model == "xpp" else 0,
                                                 "direct", "float64", viscous))
        print(f"recorded in {where}: csph validate estimates run times on this machine from it")
    except OSError as e:
        print(f"not recorded ({e.strerror}: {e.filename}): csph validate goes on estimating run times from a "
              f"conservative figure")
    results = {"box": [dict(r, model=k[0], gradient=k[1], viscous_form=k[2]) for k, r in box.items()],
               "table1": list(drops.values())}
    print(json.dumps(results))
    return results


if __name__ == "__main__":
    main()
