"""Equations of state p(rho) of weakly compressible SPH.

quadratic: p = c^2 rho^2 / (2 rho0)                      (paper eq. 9; Ellero & Tanner 2005)
linear:    p = c^2 (rho - rho0) + p_b
tait:      p = rho0 c^2 / gamma ((rho / rho0)^gamma - 1) + p_b   (Monaghan 1994; Batchelor)
"""

from __future__ import annotations


import numba as nb
import numpy as np

EOS_LINEAR = 0
EOS_QUADRATIC = 1
EOS_TAIT = 2
EOS_CODES = {"linear": EOS_LINEAR, "quadratic": EOS_QUADRATIC, "tait": EOS_TAIT}


@nb.njit(cache=True, inline="always")
def pressure_of_density(form: int, rho: float, rho0: float, c: float, p_b: float, gamma: float) -> float:
    if form == EOS_LINEAR:
        return c * c * (rho - rho0) + p_b
    if form == EOS_QUADRATIC:
        return c * c * rho * rho / (2.0 * rho0)
    x = rho / rho0
    if gamma == 7.0:
        # Tait's usual exponent by three multiplications: a general power costs a libm call per particle,
        # as much as a fifth of the evaluation outside the pair loops (the result differs in the last bits)
        x2 = x * x
        power = x2 * x2 * x2 * x
    else:
        power = x ** gamma
    return rho0 * c * c / gamma * (power - 1.0) + p_b


@nb.njit(cache=True, parallel=True)
def update_pressure(form, density, pressure, kind, fluid_kind, rho0, c, p_b, gamma, n):
    """pressure[i] = p(density[i]) for the first n particles of kind `fluid_kind`."""
    for i in nb.prange(n):
        if kind[i] == fluid_kind:
            pressure[i] = pressure_of_density(form, density[i], rho0, c, p_b, gamma)


def density_of_pressure(form: int, p, rho0: float, c: float, p_b: float, gamma: float):
    """Inverse of the equation of state (numpy; used to set up initial states)."""
    p = np.asarray(p, dtype=float)
    if form == EOS_LINEAR:
        return rho0 + (p - p_b) / (c * c)
    if form == EOS_QUADRATIC:
        return np.sqrt(2.0 * rho0 * p) / c
    return rho0 * (1.0 + gamma * (p - p_b) / (rho0 * c * c)) ** (1.0 / gamma)


def rest_pressure(form: int, rho0: float, c: float, p_b: float, gamma: float) -> float:
    """Pressure of fluid at rest at the reference density."""
    if form == EOS_QUADRATIC:
        return c * c * rho0 / 2.0
    return p_b


__all__ = ["EOS_CODES", "pressure_of_density", "update_pressure", "density_of_pressure", "rest_pressure"]
