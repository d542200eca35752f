"""Strong scaling from 1 to N ranks on one machine, with the time split into compute, halo exchange,
migration, reductions and I/O, and the memory each rank holds.

The case is a 3D box, 0.8 x 0.4 x 0.5 m, with walls, and a block of water 0.4 m on a side. The water
starts at 2 m/s towards the far wall, so particles cross the ranks' boundaries: the neighbour list is
rebuilt every few steps and particles migrate. At the default spacing of 8 mm it holds about 240,000
particles, fluid and wall. Each rank runs one numba thread, and the rank counts are interleaved in
rounds, because this machine's speed drifts by tens of percent within minutes.

    python benchmarks/mpi_scaling.py                  # 1 and 2 ranks, 2 rounds, 30 timed steps
    python benchmarks/mpi_scaling.py --ranks 1,2,4 --spacing 0.01 --steps 20 --rounds 1

It prints a table and writes benchmarks/results/mpi_scaling.json.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

CASE = {
    "name": "scaling", "dimension": 3,
    "particles": {"spacing": 0.008, "smoothing_ratio": 1.3},
    "fluid": {"density": 1000.0, "kinematic_viscosity": 1.0e-6},
    "equation_of_state": {"form": "tait", "sound_speed": 30.0},
    "scheme": {"density_diffusion": {"form": "molteni_colagrossi", "coefficient": 0.1},
               "artificial_viscosity": {"coefficient": 0.1, "alpha": 0.2}},
    "time": {"end": 1.0},
    "body_force": [0.0, 0.0, -9.81],
    "walls": [{"type": "box", "min": [0.0, 0.0, 0.0], "max": [0.8, 0.4, 0.5]}],
    "fluid_blocks": [{"min": [0.0, 0.0, 0.0], "max": [0.4, 0.4, 0.4], "hydrostatic": True,
                      "velocity": {"type": "uniform", "value": [2.0, 0.0, 0.0]}}],
    "output": {"every": 1.0},
}


def worker(case_file: str, steps: int) -> None:
    """One rank's part: set up, one warm step, `steps` timed steps, one snapshot and one checkpoint."""
    from csph.case.loader import load_case
    from csph.engine.simulation import Simulation
    from csph.io.checkpoint import write_checkpoint
    from csph.parallel.launch import communicator

    comm = communicator()
    case = load_case(case_file).case
    t0 = time.perf_counter()
    sim = Simulation(case, comm=comm)
    sim.step()
    setup = time.perf_counter() - t0
    timers0 = dict(comm.timers)
    builds0 = sim.system.neighbours.builds
    comm.barrier()
    t1 = time.perf_counter()
    for _ in range(steps):
        sim.step()
    comm.barrier()
    loop = time.perf_counter() - t1
    timers = {k: v - timers0.get(k, 0.0) for k, v in comm.timers.items()}
    # I/O: what the run loop does at an output time (gather and write a snapshot) and a checkpoint
    from csph.engine.run_parts import output_view
    from csph.io.snapshots import write_snapshot

    out = Path(tempfile.mkdtemp(prefix="csph-scaling-")) if comm.rank == 0 else None
    out = comm.bcast(str(out) if out else None)
    t2 = time.perf_counter()
    view = output_view(sim)
    comm.on_root(lambda: write_snapshot(Path(out) / "snapshot.h5", view, sim.time, sim.step_count, sim.dt))
    write_checkpoint(Path(out) / "checkpoint.h5", sim, "name: scaling\n")
    comm.barrier()
    io = time.perf_counter() - t2
    s = sim.state
    memory = s.nbytes() + sim.system.neighbours.nbytes()
    kinds = s.kind[: s.n_owned]
    mine = {"rank": comm.rank, "owned": s.n_owned, "fluid": int((kinds == 0).sum()), "wall": int((kinds == 1).sum()),
            "halo": s.n - s.n_owned, "bytes": memory,
            "busy_seconds": loop - sum(timers.values()),
            "halo_seconds": timers.get("halo", 0.0), "migration_seconds": timers.get("migration", 0.0),
            "reduction_seconds": timers.get("reduction", 0.0)}
    everyone = comm.gather(mine, root=0)
    if comm.rank == 0:
        import numba
        import shutil

        shutil.rmtree(out, ignore_errors=True)
        total = sum(r["owned"] for r in everyone)
        slowest = max(everyone, key=lambda r: r["halo_seconds"] + r["migration_seconds"] + r["reduction_seconds"])
        print(json.dumps({
            "ranks": comm.size, "threads": numba.get_num_threads(), "particles": total, "steps": steps,
            "loop_seconds": loop, "particle_steps_per_second": total * steps / loop, "setup_seconds": setup,
            "halo_seconds": slowest["halo_seconds"], "migration_seconds": slowest["migration_seconds"],
            "reduction_seconds": slowest["reduction_seconds"],
            "compute_seconds": loop - slowest["halo_seconds"] - slowest["migration_seconds"]
            - slowest["reduction_seconds"],
            "io_seconds": io, "neighbour_builds": sim.system.neighbours.builds - builds0,
            "per_rank": everyone,
        }))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ranks", default="1,2", help="rank counts, or RANKSxTHREADS, e.g. 1,2,1x2")
    parser.add_argument("--spacing", type=float, default=0.008)
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--worker", nargs=2, metavar=("CASE", "STEPS"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.worker[0], int(args.worker[1]))
        return
    case = dict(CASE, particles={"spacing": args.spacing, "smoothing_ratio": 1.3})
    folder = Path(tempfile.mkdtemp(prefix="csph-scaling-case-"))
    case_file = folder / "case.yaml"
    case_file.write_text(yaml.safe_dump(case))
    # the mpiexec of this environment (the mpich wheel's), else the one on PATH (a site or Debian MPI)
    mpiexec = shutil.which("mpiexec", path=str(Path(sys.executable).parent)) or shutil.which("mpiexec")
    results = []
    layouts = [tuple(int(x) for x in (r.split("x") if "x" in r else (r, "1"))) for r in args.ranks.split(",")]
    for round_ in range(args.rounds):
        for ranks, threads in layouts:
            env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
            done = subprocess.run([mpiexec, "-n", str(ranks), sys.executable, __file__, "--worker", str(case_file),
                                   str(args.steps)], capture_output=True, text=True, env=env)
            if done.returncode != 0:
                sys.exit(done.stderr)
            result = json.loads(done.stdout.strip().splitlines()[-1])
            result["round"] = round_
            results.append(result)
            print(f"round {round_}  {ranks} rank(s) x {threads} thread(s): "
                  f"{result['particle_steps_per_second']:.3g} particle-steps/s, "
                  f"loop {result['loop_seconds']:.2f} s = compute {result['compute_seconds']:.2f} + halo "
                  f"{result['halo_seconds']:.2f} + migration {result['migration_seconds']:.2f} + reductions "
                  f"{result['reduction_seconds']:.2f}; I/O {result['io_seconds']:.2f} s; "
                  f"{result['neighbour_builds']} rebuilds; bytes/rank "
                  f"{[r['bytes'] for r in result['per_rank']]}", flush=True)
    best = {}
    for r in results:
        key = (r["ranks"], r["threads"])
        if key not in best or r["particle_steps_per_second"] > best[key]["particle_steps_per_second"]:
            best[key] = r
    base = best[min(best)]["particle_steps_per_second"]
    for (ranks, threads), r in sorted(best.items()):
        same_round = [x for x in results if x["round"] == r["round"] and (x["ranks"], x["threads"]) == min(best)]
        print(f"{ranks} rank(s) x {threads} thread(s): best {r['particle_steps_per_second']:.3g} particle-steps/s, "
              f"speed-up {r['particle_steps_per_second'] / base:.2f} over the best of {min(best)}, "
              f"{r['particle_steps_per_second'] / same_round[0]['particle_steps_per_second']:.2f} within its round")
    out = Path(__file__).parent / "results" / "mpi_scaling.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
