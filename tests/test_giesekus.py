"""The Giesekus model in homogeneous flows: the closed-form steady shear (Bird, Armstrong & Hassager 1987)
and an independent stiff solve of the stress ODE (scipy's Radau on full 3x3 tensors)."""

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from csph.physics.homogeneous import integrate_homogeneous
from csph.physics.log_conformation import log_conformation_rate, log_from_stress, stress_from_log
from csph.physics.models.giesekus import CODE as GIESEKUS
from csph.physics.rheology import OLDROYD_B, mode_stress_rate
from csph.rheometry import Material, startup, steady, velocity_gradient

G, LAM = 200.0, 0.05  # eta_p = 10 Pa s


def giesekus(alpha, g0=G, lam=LAM):
    return np.array([[g0, lam, alpha, 0.0, 0.0]])


def steady_shear_closed_form(wi, alpha):
    """eta / eta_p, Psi1 / (eta_p lam) and Psi2 / (eta_p lam) of one mode in steady shear at Wi = lam gd
    (Bird, Armstrong & Hassager 1987, Dynamics of Polymeric Liquids vol. 1, sec. 7.3)."""
    chi = np.sqrt((np.sqrt(1 + 16 * alpha * (1 - alpha) * wi**2) - 1) / (8 * alpha * (1 - alpha) * wi**2))
    f = (1 - chi) / (1 + (1 - 2 * alpha) * chi)
    return ((1 - f) ** 2 / (1 + (1 - 2 * alpha) * f),
            2 * f * (1 - alpha * f) / (wi**2 * alpha * (1 - f)),
            -f / wi**2)


def stiff_reference(L, modes, times):
    """Total Giesekus stress (3x3) at `times` from rest: lambda tau^del + tau + (alpha lambda / eta_p) tau.tau
    = 2 eta_p D per mode, by scipy's Radau."""
    total = np.zeros((len(times), 3, 3))
    for g0, lam, alpha, *_ in modes:
        eta_p = g0 * lam

        def rhs(t, y):
            tau = y.reshape(3, 3)
            return ((L @ tau + tau @ L.T) - (tau + alpha * lam / eta_p * tau @ tau - eta_p * (L + L.T)) / lam).ravel()

        sol = solve_ivp(rhs, (0, times[-1]), np.zeros(9), method="Radau", t_eval=times, rtol=1e-11, atol=1e-12 * g0)
        assert sol.success
        total += sol.y.T.reshape(-1, 3, 3)
    return total


@pytest.mark.parametrize("alpha", [0.1, 0.5])
@pytest.mark.parametrize("wi", [0.3, 3.0, 10.0])
def test_steady_shear_is_the_closed_form(alpha, wi):
    """eta, Psi1 and Psi2 against the closed form to 1e-9 (measured: 8e-14 or better)."""
    eta_s = 1.5
    values = steady(Material(GIESEKUS, giesekus(alpha), eta_s), "shear", wi / LAM)
    eta, psi1, psi2 = steady_shear_closed_form(wi, alpha)
    eta_p = G * LAM
    assert values["eta"] == pytest.approx(eta_s + eta_p * eta, rel=1e-9)
    assert values["psi1"] == pytest.approx(eta_p * LAM * psi1, rel=1e-9)
    assert values["psi2"] == pytest.approx(eta_p * LAM * psi2, rel=1e-9)
    if wi >= 3.0:  # it has thinned: not the Oldroyd-B eta_s + eta_p
        assert values["eta"] < eta_s + 0.9 * eta_p


@pytest.mark.nojit
def test_small_rates_give_oldroyd_b_and_psi2_of_minus_alpha_psi1_over_2():
    alpha = 0.2
    values = steady(Material(GIESEKUS, giesekus(alpha), 0.0), "shear", 1e-3 / LAM)
    assert values["eta"] == pytest.approx(G * LAM, rel=1e-5)
    assert values["psi1"] == pytest.approx(2 * G * LAM**2, rel=1e-5)
    assert values["psi2"] / values["psi1"] == pytest.approx(-alpha / 2, rel=1e-4)


@pytest.mark.parametrize("flow,wi,log_form", [
    ("shear", 1.0, False), ("shear", 20.0, False), ("uniaxial", 3.0, False), ("planar", 2.0, False),
    ("shear", 20.0, True), ("uniaxial", 3.0, True),  # the log-conformation update (scheme.polymer_stress_form)
])
def test_startup_matches_a_stiff_solver(flow, wi, log_form):
    """Start-up from rest of two modes, against Radau, to 1e-8 of the largest stress component (measured:
    2.5e-12 or better). Uniaxial extension at Wi = 3 is beyond the Oldroyd-B bound (Wi = 1/2): bounded here."""
    modes = np.array([[300.0, 0.05, 0.3, 0.0, 0.0], [40.0, 0.5, 0.1, 0.0, 0.0]])
    material = Material(GIESEKUS, modes, 0.0, log_form)
    rate = wi / 0.5  # per the longest time
    times, tau = startup(material, flow, rate, 2.0, samples=20)
    L = velocity_gradient(flow, rate).reshape(3, 3)
    picks = [len(times) // 4, len(times) // 2, len(times) - 1]
    want = stiff_reference(L, modes, times[picks])
    for k, w in zip(picks, want):
        s = tau[k]
        got = np.array([[s[0], s[3], s[4]], [s[3], s[1], s[5]], [s[4], s[5], s[2]]])
        assert np.abs(got - w).max() < 1e-8 * np.abs(w).max(), (times[k], got, w)


@pytest.mark.nojit
def test_zero_mobility_is_oldroyd_b_and_the_log_rate_is_the_chain_rule():
    """alpha = 0 gives the Oldroyd-B rates; with alpha > 0, d(psi)/dt is the derivative of log(I + tau/G0)
    along the direct rate (by finite differences), so the conformation form is the same model."""
    rng = np.random.default_rng(5)
    ob = np.array([G, LAM, 1.0, 0.0, 0.0])
    g = giesekus(0.3)[0]
    for _ in range(5):
        L = rng.normal(size=9) * 10
        a = rng.normal(size=(3, 3)) * 0.4
        m = a + a.T
        psi = np.array([m[0, 0], m[1, 1], m[2, 2], m[0, 1], m[0, 2], m[1, 2]])
        tau = np.empty(6)
        stress_from_log(3, psi, G, tau)
        got, want = np.empty(6), np.empty(6)
        mode_stress_rate(GIESEKUS, 3, L, tau, giesekus(0.0)[0], got)
        mode_stress_rate(OLDROYD_B, 3, L, tau, ob, want)
        assert np.abs(got - want).max() <= 1e-13 * np.abs(want).max()
        log_conformation_rate(GIESEKUS, 3, L, psi, giesekus(0.0)[0], got)
        log_conformation_rate(OLDROYD_B, 3, L, psi, ob, want)
        assert np.abs(got - want).max() <= 1e-13 * np.abs(want).max()
        rate_tau = np.empty(6)
        mode_stress_rate(GIESEKUS, 3, L, tau, g, rate_tau)
        eps = 1e-6
        plus, minus = np.empty(6), np.empty(6)
        log_from_stress(3, tau + eps * rate_tau, G, plus)
        log_from_stress(3, tau - eps * rate_tau, G, minus)
        fd = (plus - minus) / (2 * eps)
        log_conformation_rate(GIESEKUS, 3, L, psi, g, got)
        assert np.abs(got - fd).max() < 1e-6 * np.abs(fd).max()


def test_the_homogeneous_integrator_runs_giesekus_in_both_forms_alike():
    """The engine's two constitutive updates agree in a general flow at Wi = 3 (rotation included)."""
    rng = np.random.default_rng(3)
    g = rng.normal(size=9) * 3.0 / LAM
    g[8] = -(g[0] + g[4])
    tau0 = np.zeros((1, 6))
    _, direct = integrate_homogeneous(GIESEKUS, g, giesekus(0.4), 10 * LAM, LAM / 2000, 400, tau0)
    _, logged = integrate_homogeneous(GIESEKUS, g, giesekus(0.4), 10 * LAM, LAM / 2000, 400, tau0, True)
    scale = np.abs(direct).max()
    assert scale > 0.5 * G
    assert np.abs(logged - direct).max() < 1e-8 * scale


def test_the_documented_case_validates_and_prints_its_fluid_line():
    """docs/adding-a-model.md's example case loads, passes the checks, and its summary line is the one shown."""
    import re

    from csph.case.checks import check_case
    from csph.case.derived import mode_parameters, relaxation_limit
    from csph.case.loader import load_case_text
    from csph.physics.models import model_of

    doc = (Path(__file__).resolve().parents[1] / "docs" / "adding-a-model.md").read_text(encoding="utf-8")
    (text,) = re.findall(r"```yaml\n(.*?)```", doc, re.S)
    loaded = load_case_text(text)
    assert check_case(loaded) == ([], [])
    fluid = loaded.case.fluid
    line = model_of(fluid).summary(fluid, lambda x: f"{x:.4g}")
    assert line in doc, line
    np.testing.assert_array_equal(mode_parameters(fluid), [[0.7 * 1000 * 1e-6 / 0.1, 0.1, 0.3, 0.0, 0.0]])
    assert relaxation_limit(fluid, "predictor_corrector") == 0.25 * 0.1


def test_quadratic_eos_with_giesekus_is_a_warning_and_with_oldroyd_b_not():
    """Giesekus, like XPP, has a normal stress across a shear flow (tau_yy), which the quadratic EOS cannot
    balance: its start-up channel came out 5.6 % off with it at 20 across (0.92 % with the linear EOS)."""
    from csph.case.checks import check_case
    from csph.case.loader import load_case

    base = Path(__file__).resolve().parents[1] / "cases" / "poiseuille_xpp.yaml"
    giesekus_fluid = ["fluid.model=giesekus", "fluid.modes=[{relaxation_time: 0.1, share: 1.0, mobility: 0.3}]"]
    _, warnings = check_case(load_case(base, [*giesekus_fluid, "equation_of_state.form=quadratic"]))
    assert any("cannot balance the Giesekus model's normal-stress differences" in w for w in warnings), warnings
    _, warnings = check_case(load_case(base, ["fluid.model=oldroyd_b", "fluid.modes=[{relaxation_time: 0.1, share: 1.0}]",
                                              "equation_of_state.form=quadratic"]))
    assert not any("cannot balance" in w for w in warnings), warnings
