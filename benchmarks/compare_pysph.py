"""csph beside PySPH on a 3D weakly compressible dam break: same spacing, kernel support, steps and threads.

PySPH's `dam_break_3d` example is the SPHERIC Test 2 tank (3.22 x 1 x 1 m, a water column 1.228 x 1 x
0.55 m, an obstacle) at dx = 0.02 m, Wendland quintic, h = 1.3 dx, Tait (gamma 7), artificial viscosity
0.25, c0 = 10 sqrt(2 g 0.55), a fixed step of 1e-5 s and a predictor-corrector (EPEC: two evaluations
per step, like csph's). csph runs the same tank, column, spacing, kernel support, equation of state,
sound speed, artificial viscosity, fixed step and step count, without the obstacle, with its default
walls (enough layers to fill the kernel support, so it carries more wall particles than PySPH's single
layer) and Molteni-Colagrossi density diffusion.

Throughput is reported two ways, both as particle-steps per second:
- counting every particle, fluid and wall, as PySPH's and DualSPHysics's own figures do;
- counting fluid particles only, which does not reward carrying more (cheap) wall particles.

    python benchmarks/compare_pysph.py [--threads 2] [--steps 60] [--venv /tmp/pysph-venv]

The first run creates the virtual environment and installs PySPH from PyPI (it compiles with Cython,
about 3 minutes), and PySPH compiles the case on its first run (15 to 30 s, not timed: it reports its
own "Run took" time of the stepping). Both codes run one after the other in one invocation of this
script, on the same threads.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

G = 9.81
DX = 0.02


def ensure_pysph(venv: Path) -> Path:
    pysph = venv / "bin" / "pysph"
    if pysph.exists():
        return pysph
    print(f"installing PySPH into {venv} (compiles with Cython, a few minutes)", flush=True)
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    subprocess.run([str(venv / "bin" / "pip"), "install", "-q", "pysph"], check=True)
    print(f"installed in {time.perf_counter() - t:.0f} s", flush=True)
    return pysph


def run_pysph(pysph: Path, threads: int, steps: int) -> dict:
    out = Path(tempfile.mkdtemp(prefix="pysph-db3d-"))
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    command = [str(pysph), "run", "dam_break_3d", "--openmp", "--tf", "1.0", "--max-steps", str(steps),
               "--disable-output", "-d", str(out)]
    done = subprocess.run(command, capture_output=True, text=True, env=env, cwd=out)
    text = done.stdout + done.stderr
    if done.returncode != 0:
        sys.exit(f"PySPH failed:\n{text[-3000:]}")
    took = re.search(r"Run took:\s*([0-9.]+)", text)
    if not took:
        sys.exit(f"no 'Run took' line in PySPH's output:\n{text[-3000:]}")
    # "No of particles:" then one "  name: N" line per particle array and a "Total" line
    block = text.split("No of particles:", 1)[-1]
    counts = {name: int(n) for name, n in re.findall(r"^\s+(\w+):\s*(\d+)\s*$", block, flags=re.M)
              if name != "Total"}
    return {"seconds": float(took.group(1)), "counts": counts, "steps": steps}


def csph_case() -> dict:
    c0 = 10.0 * (2.0 * G * 0.55) ** 0.5
    return {
        "name": "dam_break_3d_matched", "dimension": 3,
        "particles": {"spacing": DX, "smoothing_ratio": 1.3},
        "fluid": {"density": 1000.0, "kinematic_viscosity": 1.0e-6},
        "equation_of_state": {"form": "tait", "sound_speed": c0, "tait_exponent": 7.0},
        "scheme": {"density_diffusion": {"form": "molteni_colagrossi", "coefficient": 0.1},
                   "artificial_viscosity": {"coefficient": 0.25, "alpha": 0.25}},
        "time": {"end": 1.0, "step": 1.0e-5},
        "body_force": [0.0, 0.0, -G],
        "walls": [{"type": "box", "min": [0.0, 0.0, 0.0], "max": [3.22, 1.0, 1.0]}],
        "fluid_blocks": [{"min": [0.0, 0.0, 0.0], "max": [1.228, 1.0, 0.55], "hydrostatic": True}],
        "output": {"every": 1.0},
    }


def time_csph(case: dict, steps: int) -> None:
    """Print, as JSON, the seconds `steps` steps of the case take after one warm-up step, its particle counts
    and the time reached (run in a worker process whose NUMBA_NUM_THREADS the caller set)."""
    from csph.case.schema import Case
    from csph.engine.simulation import Simulation

    sim = Simulation(Case.model_validate(case))
    sim.step()  # compiled and warm
    t = time.perf_counter()
    for _ in range(steps):
        sim.step()
    seconds = time.perf_counter() - t
    print(json.dumps({"seconds": seconds, "counts": sim.scene.counts, "steps": steps, "time": sim.time}))


def run_worker(script: str, flag: str, threads: int, steps: int) -> dict:
    """Run `script flag steps` in a fresh process on `threads` numba threads; return its JSON line."""
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    done = subprocess.run([sys.executable, script, flag, str(steps)], capture_output=True, text=True, env=env)
    if done.returncode != 0:
        sys.exit(f"csph failed:\n{done.stderr[-3000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def run_csph(threads: int, steps: int) -> dict:
    return run_worker(__file__, "--csph-worker", threads, steps)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--venv", type=Path, default=Path(tempfile.gettempdir()) / "pysph-venv")
    parser.add_argument("--csph-worker", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.csph_worker:
        time_csph(csph_case(), args.csph_worker)
        return
    pysph = ensure_pysph(args.venv)
    peer = run_pysph(pysph, args.threads, args.steps)
    ours = run_csph(args.threads, args.steps)
    if not peer["counts"]:
        sys.exit("could not read PySPH's particle counts from its output")
    fluid_peer = peer["counts"].get("fluid")
    total_peer = sum(peer["counts"].values()) if peer["counts"] else None
    rows = []
    for name, r, total, fluid in (("PySPH", peer, total_peer, fluid_peer),
                                  ("csph", ours, sum(ours["counts"].values()), ours["counts"]["fluid"])):
        all_rate = total * r["steps"] / r["seconds"] if total else float("nan")
        fluid_rate = fluid * r["steps"] / r["seconds"] if fluid else float("nan")
        rows.append((name, total, fluid, r["seconds"], all_rate, fluid_rate))
        print(f"{name:6s} {total} particles ({fluid} fluid), {r['steps']} steps in {r['seconds']:.2f} s: "
              f"{all_rate:.3g} particle-steps/s counting all, {fluid_rate:.3g} counting fluid only "
              f"({args.threads} threads)")
    print(f"csph / PySPH: {rows[1][4] / rows[0][4]:.2f} counting all particles, "
          f"{rows[1][5] / rows[0][5]:.2f} counting fluid particles")


if __name__ == "__main__":
    main()
