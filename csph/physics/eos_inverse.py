"""The equation of state's codes and its inverse, in numpy: what building an initial state needs, kept free
of numba so that `csph validate` can build a scene without compiling (csph.physics.eos holds p(rho))."""

from __future__ import annotations

import numpy as np

EOS_LINEAR = 0
EOS_QUADRATIC = 1
EOS_TAIT = 2
EOS_CODES = {"linear": EOS_LINEAR, "quadratic": EOS_QUADRATIC, "tait": EOS_TAIT}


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


__all__ = ["EOS_CODES", "density_of_pressure", "rest_pressure"]
