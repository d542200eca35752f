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
