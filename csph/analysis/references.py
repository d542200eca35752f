"""Analytic and experimental references the validation compares with (VALIDATION.md)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np


def poiseuille_startup(y, t, L, nu, F, terms=200):
    """Start-up plane Poiseuille flow between plates at y = 0 and y = L (Morris et al. 1997,
    with the series' sign corrected as in VALIDATION.md 2)."""
    y = np.asarray(y, dtype=float)
    u = F / (2 * nu) * y * (L - y)
    for n in range(terms):
        k = 2 * n + 1
        u -= 4 * F * L**2 / (nu * np.pi**3 * k**3) * np.sin(np.pi * y * k / L) * np.exp(-(k**2) * np.pi**2 * nu * t / L**2)
    return u


def taylor_green_decay_rate(nu, L):
    """Velocity amplitude of the 2D Taylor-Green vortex decays as exp(-rate t)."""
    return 8 * np.pi**2 * nu / L**2


def surge_front_data(path: Path | None = None, sets=("MM_a2.25in", "MM_a1.125in", "KO1996")):
    """Martin & Moyce (1952) and Koshizuka & Oka (1996) surge-front points (T, Z) by set."""
    if path is None:
        path = Path(__file__).resolve().parent / "data" / "dam_break_surge_front.csv"
    out = {}
    with open(path) as f:
        rows = [r for r in csv.reader(line for line in f if not line.startswith("#"))]
    for name, T, Z in rows[1:]:
        if name in sets:
            out.setdefault(name, []).append((float(T), float(Z)))
    return {k: np.asarray(v) for k, v in out.items()}


def surge_front(position, kind, spacing):
    """Leading edge of the fluid along x: the furthest fluid particle plus half a spacing [m]."""
    return float(position[kind == 0, 0].max()) + 0.5 * spacing


def oldroyd_b_poiseuille_startup(y, t, L, nu0, beta0, lam, F, density=1000.0, terms=400):
    """Start-up plane Poiseuille flow of an Oldroyd-B fluid between plates at y = 0 and y = L, driven
    from rest by a body force F (Waters & King 1970; Xu et al. 2012 use it for SPH).

    Written as its Fourier series: u = sum_n a_n(t) sin(k_n y), tau_xy = sum_n b_n(t) cos(k_n y),
    k_n = n pi / L over odd n, where each mode obeys the linear pair
        a_n' = F_n - beta0 nu0 k_n^2 a_n - k_n b_n / rho,   lam b_n' = -b_n + (1 - beta0) rho nu0 k_n a_n,
    F_n = 4 F / (n pi), from rest; solved exactly with the 2x2 matrix exponential. The velocity does not
    depend on the density; the stress does (it is per unit volume)."""
    y = np.asarray(y, dtype=float)
    u = np.zeros_like(y)
    eta_p_over_rho = (1.0 - beta0) * nu0
    for n in range(1, 2 * terms, 2):
        k = n * np.pi / L
        # x = (a, b / rho): x' = A x + c
        A = np.array([[-beta0 * nu0 * k * k, -k], [eta_p_over_rho * k / lam, -1.0 / lam]])
        c = np.array([4.0 * F / (n * np.pi), 0.0])
        # e^{At} from the eigenvalues mu = s +- q (both with negative real part, so nothing overflows)
        s = 0.5 * np.trace(A)
        q = np.sqrt(complex(s * s - np.linalg.det(A)))
        eye = np.eye(2)
        if abs(q) * t < 1e-7:
            expm = np.exp(s * t) * (eye + t * (A - s * eye))
        else:
            mu_plus, mu_minus = s + q, s - q
            expm = (np.exp(mu_plus * t) * (A - mu_minus * eye) - np.exp(mu_minus * t) * (A - mu_plus * eye)) / (2 * q)
        x = np.linalg.solve(A, (expm.real - np.eye(2)) @ c)
        u += x[0] * np.sin(k * y)
    return u
