"""Equations of state p(rho) of weakly compressible SPH.

quadratic: p = c^2 rho^2 / (2 rho0)                      (paper eq. 9; Ellero & Tanner 2005)
linear:    p = c^2 (rho - rho0) + p_b
tait:      p = rho0 c^2 / gamma ((rho / rho0)^gamma - 1) + p_b   (Monaghan 1994; Batchelor)
"""

from __future__ import annotations


import numba as nb

from csph.physics.eos_inverse import (  # noqa: F401  (re-exported)
    EOS_CODES,
    EOS_LINEAR,
    EOS_QUADRATIC,
    EOS_TAIT,
    density_of_pressure,
    rest_pressure,
)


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


__all__ = ["EOS_CODES", "pressure_of_density", "update_pressure", "density_of_pressure", "rest_pressure"]
