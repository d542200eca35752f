"""scheme.precision: float32 (mixed precision: single-precision fields, double positions and density).
Its bit-identical restart is in test_checkpoint.py."""

import numpy as np

from tests.helpers import poiseuille_error


def poiseuille(precision, n_across=10):
    sims = []
    error = poiseuille_error(n_across, f"scheme.precision={precision}", sims=sims)
    return sims[0], error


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
