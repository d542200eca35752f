"""The dam break's surge front against Martin & Moyce (1952, a = 2.25 in) and Koshizuka & Oka (1996) at T < 3
(docs/validation.md, "Dam break"), the column released at once or by a gate lifted at a finite speed.

    python studies/dam_break_front.py [--across 20,40,80]
    python studies/dam_break_front.py --across 20 --gate 1,1.5,3

Runs cases/dam_break.yaml (or, with --gate, cases/dam_break_gate.yaml, its gate lifted at each speed V in m/s by
walls.1.motion.velocity = [0, V]) at a / across and prints the front's relative error Z_sim / Z - 1 at each
measured point (T = t sqrt(2 g / a), Z = x / a), the front measured by csph.analysis.references.surge_front, as
tests/test_validation.py does. Under a minute a run at a/20 and a/40 on one core, about 4 minutes at a/80.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from csph.analysis.references import surge_front, surge_front_data
from csph.case.loader import load_case
from csph.engine.simulation import Simulation

CASES = Path(__file__).resolve().parents[1] / "cases"
A = 0.05715  # the column's width [m]
SETS = {"MM_a2.25in": "Martin & Moyce", "KO1996": "Koshizuka & Oka"}


def front_errors(across: int, gate: float | None) -> dict:
    d0 = A / across
    case, sets = "dam_break.yaml", [f"particles.spacing={d0!r}"]
    if gate is not None:
        case, sets = "dam_break_gate.yaml", [*sets, f"walls.1.motion.velocity=[0, {gate!r}]"]
    sim = Simulation(load_case(CASES / case, sets).case)
    data = surge_front_data()
    points = sorted((T, Z, name) for name in SETS for T, Z in data[name] if 0 < T < 3)
    errors: dict[str, list] = {SETS[name]: [] for name in SETS}
    for T, Z, name in points:
        sim.advance_to(T / np.sqrt(2 * 9.81 / A))
        front = surge_front(sim.state.position, sim.state.kind, d0) / A
        errors[SETS[name]].append([T, round(100 * (front / Z - 1), 2)])
    return {"across": across, "gate_speed": gate, "errors_%": errors}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--across", default="20", help="particles across the column's width a, comma-separated")
    ap.add_argument("--gate", help="gate speeds [m/s], comma-separated (cases/dam_break_gate.yaml)")
    args = ap.parse_args()
    gates = [float(v) for v in args.gate.split(",")] if args.gate else [None]
    for across in (int(n) for n in args.across.split(",")):
        for gate in gates:
            print(json.dumps(front_errors(across, gate)), flush=True)


if __name__ == "__main__":
    main()
