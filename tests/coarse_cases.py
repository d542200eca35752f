"""The shipped cases at the coarse resolution the test suite runs them at (tests/test_cases.py serially,
tests/test_mpi.py on 1, 2 and 3 ranks), and the driver that runs them all in one process.

`python -m tests.coarse_cases OUT STEPS [NAME ...]` (under `mpiexec -n N` or alone) runs each named shipped
case (all by default) for STEPS steps into OUT/NAME, one case after the other in one process, so that the
imports and the compiled kernels are paid for once; `python -m tests.coarse_cases OUT SPECS.json` runs the
cases a JSON list of {name, case, overrides} names.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = sorted((ROOT / "cases").glob("*.yaml"))
MAX_PARTICLES = 5000  # keeps every coarse run a second or two (the 3D moulds' walls need the most)

# By case file name: overrides that make the case coarse. A periodic axis must stay
# at least three neighbour-search radii long (about 3 * 2.2 * smoothing_ratio * spacing).
COARSE: dict[str, list[str]] = {
    # 3 x 3 x 6 fluid particles in the 3D box; the walls are most of the 2,000 particles
    "quickstart": [f"particles.spacing={0.2 / 3!r}"],
    # column 10 x 20 particles (4x coarser)
    "dam_break": ["particles.spacing=5.715e-3"],
    # the same, the gate widened to the 3 wall layers at this spacing
    "dam_break_gate": ["particles.spacing=5.715e-3", "walls.1.max=[0.074295, 0.1286]"],
    # 10 across, channel 12 spacings long, the plate 4 layers thick
    "couette_moving_wall": ["particles.spacing=1e-4", "domain.max=[1.2e-3, 1.4e-3]", "walls.1.max=[1.2e-3, 1.4e-3]",
                            "fluid_blocks.0.max=[1.2e-3, 1.0e-3]"],
    # 20 x 10 particles
    "hydrostatic": ["particles.spacing=0.05"],
    # 20 particles across; the periodic length 3e-4 m is only 6 spacings at 5e-5 m, too short for the
    # neighbour search, so the channel is made 6e-4 m long (the flow does not depend on that length)
    "poiseuille_newtonian": ["particles.spacing=5e-5", "domain.max=[6.0e-4, 1.0e-3]",
                             "fluid_blocks.0.max=[6.0e-4, 1.0e-3]"],
    # 20 x 20 particles in the periodic unit square
    "taylor_green": ["particles.spacing=0.05"],
    # 10 across, channel 12 spacings long
    "poiseuille_oldroyd_b": ["particles.spacing=1e-4", "domain.max=[1.2e-3, 1.0e-3]",
                             "fluid_blocks.0.max=[1.2e-3, 1.0e-3]"],
    # 10 across
    "poiseuille_xpp": ["particles.spacing=1e-4", "domain.max=[1.2e-3, 1.0e-3]", "fluid_blocks.0.max=[1.2e-3, 1.0e-3]"],
    # the drops: 20 across the disc, 10 across the sphere's radius
    "drop_2d": ["particles.spacing=0.1"],
    "drop_stretch": ["particles.spacing=0.1"],
    # 10 x 10 particles of the two-mode XPP melt
    "xpp_melt": ["particles.spacing=0.005"],
    # 10 fluid rings
    "spin_down": ["particles.spacing=0.1"],
    # 20 across the periodic cell
    "cylinder_array": ["particles.spacing=0.005"],
    # 16 across the channel
    "cylinder_channel_oldroyd_b": ["particles.spacing=0.005"],
    # the jets: a 1.2 x 1.2 x 2 cm box at d0 = 2 mm, the nozzle widened to 3 particles
    "jet_coiling": ["particles.spacing=0.002", "walls.0.max=[0.012, 0.012, 0.02]",
                    "inlets.0.centre=[0.006, 0.006, 0.02]", "inlets.0.diameter=0.006"],
    "jet_coiling_xpp": ["particles.spacing=0.002", "walls.0.max=[0.012, 0.012, 0.02]",
                        "inlets.0.centre=[0.006, 0.006, 0.02]", "inlets.0.diameter=0.006"],
    # the melt at the Newtonian jet's sound speed, so that its first layers leave the nozzle within the
    # coarse runs' steps (at 60 m/s a step is a third as long)
    "jet_coiling_melt": ["particles.spacing=0.002", "walls.0.max=[0.012, 0.012, 0.02]",
                         "inlets.0.centre=[0.006, 0.006, 0.02]", "inlets.0.diameter=0.006",
                         "equation_of_state.sound_speed=20"],
    "two_inlet": ["particles.spacing=0.002", "walls.0.max=[0.024, 0.012, 0.02]", "inlets.0.centre=[0.006, 0.006, 0.02]",
                  "inlets.1.centre=[0.018, 0.006, 0.02]", "inlets.0.diameter=0.006", "inlets.1.diameter=0.006"],
    "two_inlet_newtonian": ["particles.spacing=0.002", "walls.0.max=[0.024, 0.012, 0.02]",
                            "inlets.0.centre=[0.006, 0.006, 0.02]", "inlets.1.centre=[0.018, 0.006, 0.02]",
                            "inlets.0.diameter=0.006", "inlets.1.diameter=0.006"],
    # the plane jets at D / 4 (1 mm), as in the stability sweep: a few hundred particles in 3 steps
    "two_inlet_2d": ["particles.spacing=1e-3"],
    "jet_2d": ["particles.spacing=1e-3"],
    # the rings shrunk to a 3.5 cm (1.6 cm) outer radius at a spacing the gate still holds 3 particles of
    "ring_die_casting": ["particles.spacing=3.75e-3", "walls.0.radius=0.035", "inlets.0.centre=[-0.035, 0, 0.01125]"],
    # the L-shaped STL mould at 3 mm, the nozzle widened to 3 particles
    "stl_mould": ["particles.spacing=0.003", "inlets.0.diameter=0.009"],
    "ring_fill": ["particles.spacing=1.6e-3", "walls.0.radius=0.016", "inlets.0.centre=[-0.016, 0, 0.005]",
                  "inlets.0.size=[0.005, 0.005]"],
}


# Under MPI, the cases whose coarse run has too few particles for 2 ranks (100 a rank) run finer: the
# channels at 20 across instead of 10
MPI_COARSE: dict[str, list[str]] = {
    "poiseuille_oldroyd_b": ["particles.spacing=5e-5", "domain.max=[1.2e-3, 1.0e-3]", "fluid_blocks.0.max=[1.2e-3, 1.0e-3]"],
    "poiseuille_xpp": ["particles.spacing=5e-5", "domain.max=[1.2e-3, 1.0e-3]", "fluid_blocks.0.max=[1.2e-3, 1.0e-3]"],
}


def mpi_coarse(name: str) -> list[str]:
    """The overrides a case runs with in the MPI tests (serially too, as their reference)."""
    return MPI_COARSE.get(name, COARSE[name])


def shipped_specs(steps: int) -> list[dict]:
    """Every shipped case at mpi_coarse for `steps` steps, as run_specs takes them."""
    return [{"name": p.stem, "case": str(p), "overrides": mpi_coarse(p.stem) + [f"time.max_steps={steps}"]}
            for p in CASES]


def run_specs(out: Path, specs: list[dict]) -> None:
    """Run each spec ({name, case, overrides}) into out/NAME, one after the other in this process, under MPI
    when launched so. A case with too few particles for the ranks is refused on every rank alike
    (csph.engine.run): its refusal goes into out/NAME.refused and the next case runs."""
    from csph.analysis.fill import FillMeasures
    from csph.case.loader import load_case
    from csph.engine.run import run_case
    from csph.errors import CaseError
    from csph.parallel.launch import communicator

    for spec in specs:
        comm = communicator()  # a fresh one per case: run.log counts its reductions
        loaded = load_case(Path(spec["case"]), tuple(spec["overrides"]))
        try:
            run_case(loaded, output_dir=out / spec["name"], progress=False, comm=comm, measures=FillMeasures)
        except CaseError as e:
            if "per rank" not in str(e):
                raise
            if comm is None or comm.rank == 0:
                (out / f"{spec['name']}.refused").write_text(str(e))


if __name__ == "__main__":
    import json

    if sys.argv[2].endswith(".json"):
        run_specs(Path(sys.argv[1]), json.loads(Path(sys.argv[2]).read_text()))
    else:
        names = set(sys.argv[3:])
        run_specs(Path(sys.argv[1]), [s for s in shipped_specs(int(sys.argv[2])) if not names or s["name"] in names])
