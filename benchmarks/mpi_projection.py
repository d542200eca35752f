"""Project the measured MPI costs to 64, 512 and 4096 ranks for the jet-coiling and ring cases.

The model, per step and rank, with n = N / P particles per rank:

    T(P) = c n_eq                                  compute (fluid-equivalent particles, kind weights)
         + t_h h(n)                                halo: pack, send, unpack, per halo particle
         + E k alpha                               E exchanges per step to k neighbour ranks, latency alpha
         + R (alpha_r log2 P)                      R reductions per step, each a tree of log2 P latencies
    h(n) = f(P) w n^(2/3)                          halo of a box with f(P) = min(6, log2 P) cut faces
                                                   (each bisection adds a face), w layers of particles

c and t_h come from benchmarks/results/mpi_scaling.json (the 2-rank runs of benchmarks/mpi_scaling.py on this machine:
c from the fastest, t_h the least per halo particle over all ranks and runs, since the halo time
includes waiting for the other rank);
the latencies are assumptions for an InfiniBand cluster with mpi4py, stated below; E and R are counted
in the code. Efficiency is T(1) / (P T(P)). Run:

    python benchmarks/mpi_scaling.py && python benchmarks/mpi_projection.py
"""

from __future__ import annotations

import json
import math
from pathlib import Path

ALPHA = 30e-6  # s per message, mpi4py Isend/Irecv with numpy packing over InfiniBand (assumed)
ALPHA_REDUCTION = 10e-6  # s per tree level of an allreduce, including Python (assumed)
NEIGHBOURS = 12  # ranks sharing a halo with a rank in a 3D bisection (typical; up to 26)
EXCHANGES = {"newtonian_csph": 6, "xpp_csph": 8}  # halo exchanges per step (two evaluations)
REDUCTIONS = 1  # allreduces per step: step, guard, stop and rebuild-plan measures in one (rebuild steps add none)
LAYERS = 3.0  # halo thickness in spacings: (2h + skin) / d0 with h = 1.3 d0
WALL_WEIGHT = 0.05  # a wall particle's cost relative to a fluid one (csph.parallel.mpi.KIND_WEIGHT)
CSPH_FACTOR = {"newtonian_csph": 1.67, "xpp_csph": 2.32}  # cost over Newtonian TSPH, 1 thread (docs/performance.md, run A)

CASES = {
    # name: (fluid particles, wall particles, model)
    "jet coiling, D/8 (cases/jet_coiling.yaml)": (45_239, 206_748, "newtonian_csph"),
    "jet coiling, D/16": (8 * 45_239, 4 * 206_748, "newtonian_csph"),
    "jet coiling XPP, D/32 (paper size)": (64 * 45_239, 16 * 206_748, "xpp_csph"),
    "ring die casting, d0/4 (cases/ring_die_casting.yaml)": (64 * 5_926, 16 * 30_990, "newtonian_csph"),
    "ring die casting, 1e7 particles": (8_000_000, 2_000_000, "newtonian_csph"),
}


def measured_constants(results: list[dict]) -> tuple[float, float]:
    """(seconds per fluid-equivalent particle-step, seconds per halo particle-step) from the best 2-rank run."""
    two = max((r for r in results if r["ranks"] == 2), key=lambda r: r["particle_steps_per_second"])
    per_rank = two["per_rank"]
    busy = max(p["busy_seconds"] for p in per_rank)
    weighted = max(p["fluid"] + WALL_WEIGHT * p["wall"] for p in per_rank)
    compute = busy / (two["steps"] * weighted)
    # the halo time includes waiting for the other rank: the least of all ranks and runs is the nearest
    # to the exchange's own cost
    halo = min(p["halo_seconds"] / (r["steps"] * p["halo"]) for r in results if r["ranks"] == 2
               for p in r["per_rank"] if p["halo"])
    return compute, halo


def step_time(fluid: float, wall: float, model: str, ranks: int, compute: float, halo: float) -> float:
    n = (fluid + wall) / ranks
    n_eq = (fluid + WALL_WEIGHT * wall) / ranks
    t = compute * CSPH_FACTOR[model] * n_eq
    if ranks > 1:
        faces = min(6.0, max(1.0, math.log2(ranks)))
        t += halo * CSPH_FACTOR[model] ** 0.5 * faces * LAYERS * n ** (2 / 3)  # more fields travel in the heavier models
        t += EXCHANGES[model] * min(NEIGHBOURS, ranks - 1) * ALPHA
        t += REDUCTIONS * ALPHA_REDUCTION * math.log2(ranks)
    return t


def main() -> None:
    results = json.loads((Path(__file__).parent / "results" / "mpi_scaling.json").read_text())
    compute, halo = measured_constants(results)
    print(f"measured: {compute * 1e6:.2f} us per fluid particle-step (Newtonian TSPH, 1 thread), "
          f"{halo * 1e6:.2f} us per halo particle-step")
    print(f"{'case':55s} {'N':>10s} " + " ".join(f"{'E(' + str(p) + ')':>8s}" for p in (64, 512, 4096))
          + "  E < 80 % beyond")
    for name, (fluid, wall, model) in CASES.items():
        t1 = step_time(fluid, wall, model, 1, compute, halo)
        efficiency = {p: t1 / (p * step_time(fluid, wall, model, p, compute, halo)) for p in (64, 512, 4096)}
        limit = next((p for p in (2 ** k for k in range(1, 16))
                      if t1 / (p * step_time(fluid, wall, model, p, compute, halo)) < 0.8), None)
        n_limit = (fluid + wall) / limit if limit else float("nan")
        print(f"{name:55s} {fluid + wall:10.3g} " + " ".join(f"{100 * efficiency[p]:7.0f}%" for p in efficiency)
              + f"  {limit} ranks ({n_limit:.3g} particles per rank)")


if __name__ == "__main__":
    main()
