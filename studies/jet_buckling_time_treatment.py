"""The plane jet's folds under each time treatment: explicit or implicit solvent viscosity, the
predictor-corrector or the extrapolated midpoint (docs/accuracy-vs-cost.md, "Implicit solvent viscosity").

    python studies/jet_buckling_time_treatment.py [--seeds 1,2,3]
        [--variants explicit,predictor_corrector implicit,extrapolated_midpoint ...]

cases/jet_2d.yaml at D / 4 in the 4 cm box of tests/test_jet_buckling.py (Re 0.4); over t = 0.15 to 0.3 s
the median of the jet's bend and the amplitude (90th percentile) of its contact point, in widths D, for
each kick seed and variant. About 40 s a run on one core; run with NUMBA_NUM_THREADS=1 beside other work.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from csph.analysis.fill import FillMeasures, excursion_amplitude
from csph.case.loader import load_case
from csph.engine.simulation import Simulation

CASE = Path(__file__).resolve().parents[1] / "cases" / "jet_2d.yaml"
D = 0.004
COARSE = ["particles.spacing=1e-3", "walls.0.max=[0.04, 0.07]", "inlets.0.centre=[0.02, 0.07]"]
TIMES = np.round(np.arange(0.15, 0.3001, 0.01), 6)
VARIANTS = ["explicit,predictor_corrector", "explicit,extrapolated_midpoint", "implicit,predictor_corrector",
            "implicit,extrapolated_midpoint"]


def folds(seed: int, viscosity: str, integrator: str) -> tuple[float, float]:
    case = load_case(CASE, COARSE + [f"inlets.0.perturbation.seed={seed}", f"time.viscosity={viscosity}",
                                     f"time.integrator={integrator}"]).case
    sim = Simulation(case)
    fill = FillMeasures(case, sim.scene)
    bend, contact = [], []
    for t in TIMES:
        sim.advance_to(float(t))
        row = fill.measure(sim.state, sim.system.neighbours.outside, float(t))
        bend.append(row["inlet0_bend"])
        contact.append(row["inlet0_excursion"])
    return float(np.median(bend)) / D, float(excursion_amplitude(np.array(contact))) / D


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="1,2,3")
    parser.add_argument("--variants", nargs="+", default=VARIANTS)
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    print("| viscosity, integrator | bend median / D | contact amplitude / D | seconds |")
    print("| --- | --- | --- | --- |")
    for variant in args.variants:
        viscosity, integrator = variant.split(",")
        figures = []
        start = time.perf_counter()
        for seed in seeds:
            figures.append(folds(seed, viscosity, integrator))
        bends = " / ".join(f"{b:.2f}" for b, _ in figures)
        amplitudes = " / ".join(f"{a:.2f}" for _, a in figures)
        print(f"| {viscosity}, {integrator.replace('_', ' ')} | {bends} | {amplitudes} | "
              f"{time.perf_counter() - start:.0f} |", flush=True)


if __name__ == "__main__":
    main()
