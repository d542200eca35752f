"""The log-conformation form of the constitutive update (csph.physics.log_conformation).

In a homogeneous flow the log form and the direct stress form are two exact rewritings of one ODE, so
integrated by the same fourth-order Runge-Kutta with a small step they must agree to round-off; the
direct form is itself checked against closed forms and scipy's Radau in test_rheology.py.
"""

from pathlib import Path

import numpy as np
import pytest

from csph.case.loader import load_case
from csph.engine.simulation import Simulation
from csph.physics.log_conformation import (
    log_conformation_rate, log_from_stress, stress_from_log, symmetric_eigen3,
)
from csph.physics.homogeneous import integrate_homogeneous
from csph.physics.rheology import OLDROYD_B, XPP, mode_stress_rate
from csph.rheometry import Material, startup

CASES = Path(__file__).resolve().parents[1] / "cases"

OB_MODE = np.array([[2.0, 1.0, 1.0, 0.0, 0.0]])
XPP_MODE = np.array([[2.0, 1.0, 0.3, 2.0 / 3.0, 0.1]])


def symmetric(rng, scale=1.0):
    m = rng.normal(size=(3, 3)) * scale
    return m + m.T


@pytest.mark.nojit
@pytest.mark.parametrize("which", ["random", "repeated", "diagonal", "zero", "block_2d", "wide_range"])
def test_jacobi_eigen_decomposition_to_round_off(which):
    rng = np.random.default_rng(3)
    if which == "random":
        a = symmetric(rng)
    elif which == "repeated":  # a double eigenvalue in a rotated frame
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        a = q @ np.diag([2.0, 2.0, -1.0]) @ q.T
    elif which == "diagonal":
        a = np.diag([3.0, -1.0, 0.5])
    elif which == "zero":
        a = np.zeros((3, 3))
    elif which == "block_2d":
        a = np.array([[1.0, 0.7, 0.0], [0.7, -2.0, 0.0], [0.0, 0.0, 0.3]])
    else:  # eigenvalues from 1e-6 to 1e3, as in a strongly stretched conformation's logarithm
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        a = q @ np.diag([1e3, 1.0, 1e-6]) @ q.T
    values = np.empty(3)
    vectors = np.empty((3, 3))
    work = a.copy()
    symmetric_eigen3(work, values, vectors)
    scale = max(np.abs(a).max(), 1e-300)
    assert np.abs(vectors @ np.diag(values) @ vectors.T - a).max() <= 1e-14 * scale + 1e-300
    assert np.abs(vectors.T @ vectors - np.eye(3)).max() < 1e-14
    assert np.abs(np.sort(values) - np.linalg.eigvalsh(a)).max() <= 1e-14 * scale + 1e-300


@pytest.mark.nojit
def test_stress_and_log_conformation_round_trip():
    rng = np.random.default_rng(5)
    g0 = 7.0
    for _ in range(20):
        psi = np.zeros(6)
        # conformation eigenvalues within e^-3 to e^3: the round trip loses about eps * cond(c)
        m = symmetric(rng, 0.5)
        psi[:] = (m[0, 0], m[1, 1], m[2, 2], m[0, 1], m[0, 2], m[1, 2])
        tau = np.empty(6)
        stress_from_log(3, psi, g0, tau)
        conf = np.eye(3) + np.array([[tau[0], tau[3], tau[4]], [tau[3], tau[1], tau[5]], [tau[4], tau[5], tau[2]]]) / g0
        assert np.all(np.linalg.eigvalsh(conf) > 0)
        back = np.empty(6)
        log_from_stress(3, tau, g0, back)
        assert np.abs(back - psi).max() < 1e-12 * max(1.0, np.abs(psi).max())
    # no conformation has a stress with I + tau/G0 indefinite
    bad = np.empty(6)
    log_from_stress(3, np.array([-2 * g0, 0, 0, 0, 0, 0.0]), g0, bad)
    assert np.isnan(bad).any()


def flow_gradient(flow, rate, rng=None):
    g = np.zeros(9)
    if flow == "shear":
        g[1] = rate
    elif flow == "uniaxial":
        g[0], g[4], g[8] = rate, -rate / 2, -rate / 2
    elif flow == "planar":
        g[0], g[4] = rate, -rate
    else:  # a general traceless gradient, rotation included
        g = rng.normal(size=9) * rate
        g[8] = -(g[0] + g[4])
    return g


@pytest.mark.nojit
@pytest.mark.parametrize("model,mode", [(OLDROYD_B, OB_MODE), (XPP, XPP_MODE)], ids=["oldroyd_b", "xpp"])
@pytest.mark.parametrize("flow,rate", [("shear", 0.1), ("shear", 10.0), ("uniaxial", 0.4), ("planar", 1.0),
                                       ("general", 0.3), ("general", 3.0)])
def test_log_form_matches_the_direct_form_in_homogeneous_flows(model, mode, flow, rate):
    if model == OLDROYD_B and flow == "general" and rate > 1:
        pytest.skip("Oldroyd-B has no bounded stress at this extension rate")
    g = flow_gradient(flow, rate, np.random.default_rng(11))
    tau0 = np.zeros((1, 6))
    t_dir, direct = integrate_homogeneous(model, g, mode, 4.0, 1e-3, 400, tau0)
    t_log, logged = integrate_homogeneous(model, g, mode, 4.0, 1e-3, 400, tau0, True)
    assert np.array_equal(t_dir, t_log)
    scale = np.abs(direct).max()
    assert scale > 0.05 * mode[0, 0]  # the flow strains the polymer
    assert np.abs(logged - direct).max() < 1e-9 * scale


@pytest.mark.nojit
def test_log_form_restarts_from_a_stressed_state():
    """A start from a given stress (the rheometer's chunked steady sweeps) continues the same solution."""
    g = flow_gradient("shear", 2.0)
    tau0 = np.zeros((1, 6))
    _, whole = integrate_homogeneous(XPP, g, XPP_MODE, 2.0, 1e-3, 2000, tau0, True)
    _, half = integrate_homogeneous(XPP, g, XPP_MODE, 1.0, 1e-3, 1000, tau0, True)
    _, rest = integrate_homogeneous(XPP, g, XPP_MODE, 1.0, 1e-3, 1000, np.ascontiguousarray(half[-1]), True)
    assert np.abs(rest[-1] - whole[-1]).max() < 1e-11 * np.abs(whole[-1]).max()


@pytest.mark.nojit
@pytest.mark.parametrize("model,mode", [(OLDROYD_B, OB_MODE), (XPP, XPP_MODE)], ids=["oldroyd_b", "xpp"])
def test_2d_storage_gives_the_3d_rate_of_a_plane_flow(model, mode):
    """2D storage (xx, yy, xy, zz) with a 2x2 gradient gives the 3D rate of the same plane flow."""
    rng = np.random.default_rng(2)
    for _ in range(10):
        L2 = rng.normal(size=4)
        L3 = np.zeros(9)
        L3[[0, 1, 3, 4]] = L2
        psi3 = np.zeros(6)
        psi3[[0, 1, 2, 3]] = rng.normal(size=4)  # xx, yy, zz, xy; no xz, yz in a plane flow
        psi2 = psi3[[0, 1, 3, 2]].copy()
        r3 = np.empty(6)
        r2 = np.empty(4)
        log_conformation_rate(model, 3, L3, psi3, mode[0], r3)
        log_conformation_rate(model, 2, L2, psi2, mode[0], r2)
        assert np.abs(r2 - r3[[0, 1, 3, 2]]).max() < 1e-12 * np.abs(r3).max()
        assert abs(r3[4]) < 1e-14 and abs(r3[5]) < 1e-14


@pytest.mark.nojit
def test_log_rate_is_the_chain_rule_of_the_direct_rate():
    """d(psi)/dt equals the derivative of log(I + tau/G0) along the direct stress rate, by finite differences."""
    rng = np.random.default_rng(8)
    g0 = XPP_MODE[0, 0]
    for _ in range(5):
        L = rng.normal(size=9)
        tau = np.zeros(6)
        m = symmetric(rng, 0.5)
        psi = np.array([m[0, 0], m[1, 1], m[2, 2], m[0, 1], m[0, 2], m[1, 2]])
        stress_from_log(3, psi, g0, tau)
        rate_tau = np.empty(6)
        mode_stress_rate(XPP, 3, L, tau, XPP_MODE[0], rate_tau)
        eps = 1e-6
        plus = np.empty(6)
        minus = np.empty(6)
        log_from_stress(3, tau + eps * rate_tau, g0, plus)
        log_from_stress(3, tau - eps * rate_tau, g0, minus)
        want = (plus - minus) / (2 * eps)
        got = np.empty(6)
        log_conformation_rate(XPP, 3, L, psi, XPP_MODE[0], got)
        assert np.abs(got - want).max() < 1e-6 * np.abs(want).max()


def test_rheometer_uses_the_cases_form():
    """`csph rheometry` runs the update the case's runs use; both forms give the same start-up curve."""
    direct = Material(XPP, XPP_MODE, 0.0)
    logged = Material(XPP, XPP_MODE, 0.0, log_conformation=True)
    _, a = startup(direct, "uniaxial", 3.0, 3.0, samples=20)
    _, b = startup(logged, "uniaxial", 3.0, 3.0, samples=20)
    assert np.abs(a - b).max() < 1e-9 * np.abs(a).max()


def test_engine_log_form_follows_the_direct_form_in_a_channel():
    """The XPP CSPH channel start-up with either form: velocities and stresses agree to the time
    discretisation's difference (both forms are second order in dt), and the log form's stress is
    G0 (exp(psi) - I) of its state."""
    overrides = ["particles.spacing=1e-4", "domain.max=[1.2e-3, 1.0e-3]", "fluid_blocks.0.max=[1.2e-3, 1.0e-3]"]
    runs = {}
    for form in ("direct", "log_conformation"):
        sim = Simulation(load_case(CASES / "poiseuille_xpp.yaml",
                                   overrides + [f"scheme.polymer_stress_form={form}"]).case)
        sim.advance_to(0.2)
        runs[form] = sim
    a, b = runs["direct"].state, runs["log_conformation"].state
    ia, ib = np.argsort(a.id[: a.n_owned]), np.argsort(b.id[: b.n_owned])
    fluid = a.kind[ia] == 0
    u_scale = np.abs(a.velocity[ia][fluid]).max()
    tau_scale = np.abs(a.polymer_stress[ia][fluid]).max()
    assert u_scale > 0 and tau_scale > 0
    assert np.abs(a.velocity[ia][fluid] - b.velocity[ib][fluid]).max() < 1e-4 * u_scale
    assert np.abs(a.polymer_stress[ia][fluid] - b.polymer_stress[ib][fluid]).max() < 1e-4 * tau_scale
    assert "polymer_stress_start" not in b.row_names() and "log_conformation" in b.row_names()
    g0 = runs["log_conformation"].options.mode_parameters[0, 0]
    k = int(np.flatnonzero(b.kind[: b.n_owned] == 0)[0])
    tau = np.empty(4)
    stress_from_log(2, b.log_conformation[k, 0], g0, tau)
    assert np.array_equal(tau, b.polymer_stress[k, 0])
