"""scheme.precision: float32 (mixed precision: single-precision fields, double positions)."""

from pathlib import Path

import numpy as np

from csph.case.loader import load_case
from csph.engine.simulation import Simulation
from csph.analysis.references import poiseuille_startup
from csph.io.checkpoint import read_checkpoint, restore_simulation, write_checkpoint
from tests.test_curved import loaded
from tests.test_inlets import slot_case

CASES = Path(__file__).resolve().parents[1] / "cases"


def poiseuille(precision, n_across=10):
    L, nu, F = 1e-3, 1e-6, 2e-4
    d0 = L / n_across
    sim = Simulation(load_case(CASES / "poiseuille_newtonian.yaml", [
        f"particles.spacing={d0}", f"domain.max=[{12 * d0!r}, {L!r}]", f"fluid_blocks.0.max=[{12 * d0!r}, {L!r}]",
        f"scheme.precision={precision}"]).case)
    umax = F * L**2 / (8 * nu)
    worst = 0.0
    for t in (0.0225, 0.1125, 1.0):
        sim.advance_to(t)
        fluid = sim.state.kind == 0
        y = sim.state.position[fluid, 1]
        u = sim.state.velocity[fluid, 0]
        worst = max(worst, np.abs(u - poiseuille_startup(y, t, L, nu, F)).max() / umax)
    return sim, worst


def test_float32_keeps_double_positions_and_the_accuracy_of_a_channel_flow():
    """The start-up channel at 10 across (about 1,500 steps): single precision changes the error against
    the analytic solution by less than 1 % of itself, and its fields are float32, its positions float64."""
    single, error32 = poiseuille("float32")
    double, error64 = poiseuille("float64")
    s = single.state
    for name in ("position", "position_start", "density", "density_start"):
        assert getattr(s, name).dtype == np.float64, name
    for name in ("velocity", "pressure", "mass", "acceleration", "density_rate", "no_slip_velocity"):
        assert getattr(s, name).dtype == np.float32, name
    # the density still evolves: its increments of about 1e-9 rho0 per step would round away in float32
    fluid = s.kind[: s.n_owned] == 0
    assert np.abs(s.density[: s.n_owned][fluid] - 1000.0).max() > 1e-6
    assert error64 < 0.013 and abs(error32 - error64) < 0.01 * error64, (error32, error64)
    a, b = double.state, single.state
    ia, ib = np.argsort(a.id[: a.n_owned]), np.argsort(b.id[: b.n_owned])
    fluid = a.kind[ia] == 0
    u = np.abs(a.velocity[ia][fluid]).max()
    # the two runs differ, by round-off in single precision grown over the run, but little
    difference = np.abs(a.velocity[ia][fluid] - b.velocity[ib][fluid]).max()
    assert 0 < difference < 1e-3 * u
    assert single.state.nbytes() < 0.66 * double.state.nbytes()  # measured 0.64 (2D, state only)


def test_float32_restart_is_bit_identical(tmp_path):
    """An inlet run (particles appended and released) in single precision, checkpointed and restored."""
    data = slot_case()
    data.setdefault("scheme", {})["precision"] = "float32"
    case = loaded(data).case
    steps = 120
    straight = Simulation(case)
    for _ in range(steps):
        straight.step()
    first = Simulation(case)
    for _ in range(steps // 2):
        first.step()
    resumed = restore_simulation(read_checkpoint(write_checkpoint(tmp_path / "c.h5", first, "name: x\n")), case)
    assert resumed.state.velocity.dtype == np.float32
    for _ in range(steps - steps // 2):
        resumed.step()
    a, b = straight.state, resumed.state
    ia, ib = np.argsort(a.id[: a.n_owned]), np.argsort(b.id[: b.n_owned])
    for name in ("position", "velocity", "density", "pressure", "kind"):
        assert np.array_equal(getattr(a, name)[ia], getattr(b, name)[ib]), name
    assert straight.state.n > first.state.n
