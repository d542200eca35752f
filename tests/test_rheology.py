"""Constitutive models in homogeneous flows (docs/validation.md): closed forms and an independent stiff solve."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from csph.physics.rheology import OLDROYD_B, XPP
from csph.rheometry import Material, startup, steady, velocity_gradient

G, LAM = 200.0, 0.05  # eta_p = 10 Pa s


def ucm(model=OLDROYD_B, params=None, solvent=0.0):
    params = np.array([[G, LAM, 1.0, 0.0, 0.0]]) if params is None else np.asarray(params, float)
    return Material(model, params, solvent)


def at(times, values, t):
    k = int(np.argmin(np.abs(times - t)))
    assert abs(times[k] - t) < 1e-9 * max(t, 1.0), (times[k], t)
    return values[k]


@pytest.mark.nojit
def test_ucm_startup_shear_is_exact():
    gd = 7.0
    eta_p = G * LAM
    times, tau = startup(ucm(), "shear", gd, 5 * LAM, samples=50)
    assert len(times) > 20
    for t, s in zip(times[1:], tau[1:]):
        e = np.exp(-t / LAM)
        xy = eta_p * gd * (1 - e)
        xx = 2 * eta_p * LAM * gd**2 * (1 - e * (1 + t / LAM))
        assert s[3] == pytest.approx(xy, rel=1e-8)
        assert s[0] == pytest.approx(xx, rel=1e-8)
        assert abs(s[1]) < 1e-12 * abs(xx) and abs(s[2]) < 1e-12 * abs(xx)


@pytest.mark.parametrize("wi", [0.1, 0.3, 0.45])
def test_oldroyd_b_steady_extension_is_exact(wi):
    eta_p, eta_s = G * LAM, 3.0
    ed = wi / LAM
    uni = steady(ucm(solvent=eta_s), "uniaxial", ed)["eta_E"]
    assert uni == pytest.approx(3 * eta_s + 3 * eta_p / ((1 - 2 * wi) * (1 + wi)), rel=1e-8)
    planar = steady(ucm(solvent=eta_s), "planar", ed / 2)["eta_P"]  # planar diverges at lambda ed = 1/2
    assert planar == pytest.approx(4 * eta_s + 4 * eta_p / (1 - wi**2), rel=1e-8)


def test_oldroyd_b_unbounded_extension_is_reported_as_nan():
    assert np.isnan(steady(ucm(), "uniaxial", 0.6 / LAM)["eta_E"])


@pytest.mark.nojit
def test_oldroyd_b_steady_shear():
    eta_s = 1.5
    values = steady(ucm(solvent=eta_s), "shear", 3.0 / LAM)
    assert values["eta"] == pytest.approx(eta_s + G * LAM, rel=1e-8)
    assert values["psi1"] == pytest.approx(2 * G * LAM**2, rel=1e-8)
    assert abs(values["psi2"]) < 1e-10 * values["psi1"]


# --- XPP against an independent solve --------------------------------------------------------

XPP_MODES = np.array([
    # G0, lambda0b, r, nu = 2/q, alpha
    [300.0, 0.05, 0.4, 2.0 / 3.0, 0.15],
    [40.0, 0.5, 0.25, 2.0 / 5.0, 0.1],
])


def xpp_reference(L, modes, times):
    """Total XPP stress (3x3) at `times` by scipy's Radau on full tensors, with eq. 19's factor 3 not squared
    (csph.physics.models.xpp)."""
    total = np.zeros((len(times), 3, 3))
    eye = np.eye(3)
    D = 0.5 * (L + L.T)
    for g0, lam, r, nu, alpha in modes:
        def rhs(t, y):
            tau = y.reshape(3, 3)
            Lam = np.sqrt(1 + abs(np.trace(tau)) / (3 * g0))
            f = 2 / r * np.exp(nu * (Lam - 1)) * (1 - 1 / Lam) + (1 - alpha * np.trace(tau @ tau) / (3 * g0**2)) / Lam**2
            return (L @ tau + tau @ L.T - f / lam * tau - g0 / lam * (f - 1) * eye - alpha / (lam * g0) * tau @ tau
                    + 2 * g0 * D).ravel()
        sol = solve_ivp(rhs, (0, times[-1]), np.zeros(9), method="Radau", t_eval=times, rtol=1e-11, atol=1e-12 * g0)
        assert sol.success
        total += sol.y.T.reshape(-1, 3, 3)
    return total


@pytest.mark.parametrize("flow", ["shear", "uniaxial", "planar"])
@pytest.mark.parametrize("wi", [0.01, 1.0, 100.0])
def test_xpp_startup_matches_a_stiff_solver(flow, wi):
    material = Material(XPP, XPP_MODES, 0.0)
    rate = wi / 0.5  # per the longest backbone time
    t_end = 2.0
    times, tau = startup(material, flow, rate, t_end, samples=20)
    L = velocity_gradient(flow, rate).reshape(3, 3)
    picks = times[[len(times) // 4, len(times) // 2, -1]]
    want = xpp_reference(L, XPP_MODES, picks)
    for t, w in zip(picks, want):
        got = at(times, tau, t)
        full = np.array([[got[0], got[3], got[4]], [got[3], got[1], got[5]], [got[4], got[5], got[2]]])
        scale = np.abs(w).max()
        assert np.abs(full - w).max() < 1e-6 * scale, (t, full, w)


def test_xpp_small_rate_limits():
    """eta -> eta_s + sum G0 lam, Psi1 -> 2 sum G0 lam^2, Psi2 / Psi1 -> -alpha / 2 (one mode)."""
    g0, lam, alpha = 300.0, 0.05, 0.15
    material = Material(XPP, np.array([[g0, lam, 0.4, 2.0 / 3.0, alpha]]), 2.0)
    values = steady(material, "shear", 1e-3 / lam)
    assert values["eta"] == pytest.approx(2.0 + g0 * lam, rel=1e-5)
    assert values["psi1"] == pytest.approx(2 * g0 * lam**2, rel=1e-4)
    assert values["psi2"] / values["psi1"] == pytest.approx(-alpha / 2, rel=1e-3)


@pytest.mark.nojit
def test_xpp_with_alpha_zero_and_small_rates_is_oldroyd_b_like():
    """At vanishing rates every XPP mode relaxes like an Oldroyd-B mode of the same G0 and lambda0b."""
    xpp = Material(XPP, np.array([[G, LAM, 0.5, 1.0, 0.0]]), 0.0)
    t, a = startup(xpp, "shear", 1e-4 / LAM, 3 * LAM, samples=10)
    _, b = startup(ucm(), "shear", 1e-4 / LAM, 3 * LAM, samples=10)
    np.testing.assert_allclose(a[:, 3], b[:, 3], rtol=1e-6, atol=1e-12)
