"""Where a jet's contact point lies: the sections of the rope that the contact-point measure walks, per snapshot
(docs/scenes.md, the melt jet).

    python studies/jet_sections.py RUN [--last 6] [--inlet 0]

For each of the run's last snapshots: the contact point's offset (inlet{k}_excursion), the fall height, and the
radius within which 95 % of the fluid in the lowest 2 D lies (the puddle); then each section of the first walk
from the nozzle (csph.analysis.fill.jet_rope): its mean distance s below the exit, its centroid's offset from the
axis and its mean downstream speed, in D and in the inlet speed U, down to the section that ends the walk
("slow": falling slower than U / 10, landed; "wide": in a slab where the fluid spreads sideways, a pile's top or a
pool). The contact point is the last section before the end. Reads the run folder only (seconds).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from csph.analysis.fill import snapshot_fill_measures
from csph.case.loader import load_case
from csph.io.snapshots import read_snapshot
from csph.scene.inlets import inlet_geometry
from csph.sph.kinds import FLUID


def puddle(case, snapshot: Path, inlet) -> tuple[float, float] | None:
    """(fall height, 95th percentile of the distance from the axis over the fluid in the lowest 2 D), in m; None
    where the snapshot holds no fluid yet."""
    snap = read_snapshot(snapshot)
    x = snap["position"][snap["kind"] == FLUID]
    if len(x) == 0:
        return None
    geometry = inlet_geometry(case, inlet)
    relative = x - geometry.centre
    along = relative @ geometry.normal
    lateral = np.sqrt(np.maximum((relative * relative).sum(axis=1) - along * along, 0.0))
    lowest = along > along.max() - 2.0 * inlet.diameter
    return float(along.max()), float(np.percentile(lateral[lowest], 95))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run", type=Path, help="A csph run folder.")
    parser.add_argument("--last", type=int, default=6, help="How many of the last snapshots (default 6).")
    parser.add_argument("--inlet", type=int, default=0, help="Which inlet's jet (default 0).")
    args = parser.parse_args(argv)
    if not (args.run / "case.yaml").is_file():
        parser.error(f"{args.run} is not a csph run folder (no case.yaml in it); give the folder `csph run` wrote")
    case = load_case(args.run / "case.yaml").case
    if not 0 <= args.inlet < len(case.inlets):
        parser.error(f"--inlet {args.inlet}: the run's case has {len(case.inlets)} inlet(s), numbered from 0")
    inlet = case.inlets[args.inlet]
    D, U = inlet.diameter, inlet.velocity
    _, rows = snapshot_fill_measures(args.run, with_traces=True)
    snapshots = sorted((args.run / "snapshots").glob("snapshot_*.h5"))
    for row, snapshot in list(zip(rows, snapshots))[-args.last:]:
        measured = puddle(case, snapshot, inlet)
        if measured is None:
            print(f"t = {row['time']:.4g} s: no fluid yet")
            continue
        height, radius = measured
        print(f"t = {row['time']:.4g} s: contact point {row[f'inlet{args.inlet}_excursion'] / D:.2f} D off the "
              f"axis; fall height {height / D:.2f} D; puddle radius (95 %) {radius / D:.2f} D")
        for s, offset, down, end in row["traces"][args.inlet]:
            print(f"    s {s / D:6.2f} D  offset {offset / D:5.2f} D  down {down / U:5.2f} U  {end}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
