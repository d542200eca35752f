"""The cost of the point-in-mould test (csph.scene.stl.Surface.inside) on finely tessellated moulds, and
the fill measures' share of a step for a case whose fluid fills such a mould.

A torus ring (ring radius 40 mm, tube radius 12 mm) is tessellated into 10^3 and 10^5 triangles (and
more with --facets) and written as a binary STL into a temporary folder. For each it prints the time to
read and check the surface, to build its column grid, the time per point of `inside` on random points
in the bounding box, and how many of them disagree with the generalised winding number
(csph.scene.stl.winding_number, on up to `--reference` points and 4e7 point-facet pairs; its cost per
point is printed too). Then
it fills the finest mould with fluid at d0 = 2 mm (a fluid block cut to the mould), runs a few steps and
prints the mean time of a step and the best of three of a diagnostics row's fill measures (lost
particles, fill fraction), and their ratio. (A run writes a row every `output.every`, hundreds of steps
apart in the shipped cases, so the measures' share of the run is that ratio over the steps per row.)

    python benchmarks/stl_containment_bench.py [--facets 1000,100000] [--steps 5] [--reference 2000]

Run it on an idle machine; the figures are wall-clock times on one process.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

RING, TUBE = 0.04, 0.012  # [m]


def torus(around: int, across: int, ring: float = RING, tube: float = TUBE):
    """(vertices (around x across, 3), faces (2 around across, 3)) of a closed torus about the z axis,
    centred on (ring + tube) (1, 1, 1), its normals pointing out."""
    u = 2 * np.pi * np.arange(around) / around
    v = 2 * np.pi * np.arange(across) / across
    uu, vv = np.meshgrid(u, v, indexing="ij")
    r = ring + tube * np.cos(vv)
    vertices = np.stack([r * np.cos(uu), r * np.sin(uu), tube * np.sin(vv)], axis=-1).reshape(-1, 3)
    vertices += ring + tube
    i, j = np.meshgrid(np.arange(around), np.arange(across), indexing="ij")
    a = i * across + j
    b = ((i + 1) % around) * across + j
    c = ((i + 1) % around) * across + (j + 1) % across
    d = i * across + (j + 1) % across
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return vertices, faces


def torus_with(facets: int):
    """A torus of about `facets` triangles, the tube divided about 1/5 as finely as the ring."""
    across = max(4, int(round(np.sqrt(facets / 10.0))))
    around = max(8, int(round(facets / (2 * across))))
    return torus(around, across)


def write_binary_stl(path: Path, vertices: np.ndarray, faces: np.ndarray) -> Path:
    """A binary STL of the triangles, with their unit normals."""
    tri = vertices[faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
    record = np.zeros(len(faces), dtype=[("normal", "<f4", 3), ("vertices", "<f4", (3, 3)), ("attribute", "<u2")])
    record["normal"] = normal
    record["vertices"] = tri
    with open(path, "wb") as f:
        f.write(b"csph torus".ljust(80, b" "))
        f.write(np.uint32(len(faces)).tobytes())
        f.write(record.tobytes())
    return path


def read(path: Path, d0: float):
    from csph.scene.stl import read_surface

    return read_surface(SimpleNamespace(file=str(path), translate=None, scale=1.0), 0, d0)


def random_points(surface, n: int, seed: int = 0) -> np.ndarray:
    lo, hi = surface.vertices.min(axis=0), surface.vertices.max(axis=0)
    pad = 0.05 * (hi - lo)
    return lo - pad + np.random.default_rng(seed).random((n, 3)) * (hi - lo + 2 * pad)


def containment(folder: Path, facets: int, points: int, reference: int) -> dict:
    from csph.scene.stl import column_grid, winding_number

    path = write_binary_stl(folder / f"torus_{facets}.stl", *torus_with(facets))
    started = time.perf_counter()
    surface = read(path, 0.002)
    read_s = time.perf_counter() - started
    started = time.perf_counter()
    surface.columns
    build_s = time.perf_counter() - started
    x = random_points(surface, points)
    started = time.perf_counter()
    inside = surface.inside(x)
    query_s = time.perf_counter() - started
    m = max(1, min(reference, points, int(4e7 // len(surface.faces))))  # the reference costs points x facets
    started = time.perf_counter()
    expected = winding_number(x[:m], surface.vertices, surface.faces) > 0.5
    winding_s = time.perf_counter() - started
    shape = column_grid(surface.vertices, surface.faces)[2]
    return {"facets": len(surface.faces), "read_s": read_s, "build_s": build_s, "columns": int(np.prod(shape)),
            "query_ns": 1e9 * query_s / points, "winding_ns": 1e9 * winding_s / m, "inside": int(inside.sum()),
            "points": points, "compared": m, "disagree": int(np.count_nonzero(inside[:m] != expected))}


def filled_mould(folder: Path, facets: int, steps: int) -> dict:
    import yaml

    from csph.analysis.fill import FillMeasures
    from csph.case.loader import load_case
    from csph.engine.simulation import Simulation

    path = write_binary_stl(folder / "mould.stl", *torus_with(facets))
    top = 2 * (RING + TUBE)
    data = {"name": "torus_fill", "dimension": 3, "particles": {"spacing": 0.002},
            "fluid": {"density": 1000.0, "kinematic_viscosity": 1e-3},
            "equation_of_state": {"form": "linear", "sound_speed": 10.0},
            "time": {"end": 1.0}, "body_force": [0, 0, -9.81],
            "walls": [{"type": "stl", "file": str(path)}],
            "fluid_blocks": [{"min": [0, 0, 0], "max": [top, top, top]}],
            "output": {"every": 1.0}}
    (folder / "case.yaml").write_text(yaml.safe_dump(data))
    case = load_case(folder / "case.yaml").case
    started = time.perf_counter()
    sim = Simulation(case)
    setup_s = time.perf_counter() - started
    fill = FillMeasures(case, sim.scene)
    sim.step()  # compiles what the disk cache does not hold
    fill.measure(sim.state, 0)
    started = time.perf_counter()
    for _ in range(steps):
        sim.step()
    step_s = (time.perf_counter() - started) / steps
    measure_s = np.inf
    for _ in range(3):
        started = time.perf_counter()
        row = fill.measure(sim.state, sim.system.neighbours.outside)
        measure_s = min(measure_s, time.perf_counter() - started)
    return {"facets": len(sim.scene.surfaces[0].faces), "counts": sim.particle_counts(), "setup_s": setup_s,
            "step_s": step_s, "measure_s": measure_s, "lost": row["lost_particles"],
            "fill_fraction": row["fill_fraction"]}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--facets", default="1000,100000", help="triangle counts of the moulds, comma-separated")
    parser.add_argument("--points", type=int, default=200_000, help="random points per mould")
    parser.add_argument("--reference", type=int, default=2000, help="points checked against the winding number")
    parser.add_argument("--steps", type=int, default=5, help="steps timed in the filled mould")
    args = parser.parse_args()
    facets = [int(f) for f in args.facets.split(",")]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        started = time.perf_counter()
        containment(folder, 100, 10, 10)  # loads (or compiles) the kernels, so that the figures leave that out
        print(f"kernels loaded or compiled in {time.perf_counter() - started:.2f} s")
        print("facets   read [s]  build [s]  columns  inside [ns/point]  winding [ns/point]  disagree")
        for f in facets:
            r = containment(folder, f, args.points, args.reference)
            print(f"{r['facets']:7d}  {r['read_s']:8.3f}  {r['build_s']:9.4f}  {r['columns']:7d}  "
                  f"{r['query_ns']:17.1f}  {r['winding_ns']:18.0f}  {r['disagree']} of {r['compared']}")
        r = filled_mould(folder, max(facets), args.steps)
        print(f"filled mould of {r['facets']} facets: {r['counts']}, scene {r['setup_s']:.2f} s, "
              f"step {r['step_s']:.4f} s, fill measures of a diagnostics row {r['measure_s']:.4f} s "
              f"({100 * r['measure_s'] / r['step_s']:.2f} % of a step; lost {r['lost']}, "
              f"fill fraction {r['fill_fraction']:.3f})")


if __name__ == "__main__":
    main()
