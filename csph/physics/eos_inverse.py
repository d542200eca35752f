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


def hydrostatic_density(form: int, depth, g: float, rho0: float, c: float, gamma: float):
    """Density at `depth` below a free surface at the rest pressure in a column at rest under gravity g, for
    the weakly compressible fluid itself: dp/d(depth) = rho(p) g integrated exactly with the equation of
    state, so that each layer carries the weight of the denser fluid above it (rho0 g depth, the
    incompressible pressure, leaves the column short of its weight by g depth / (2 c^2) and it sinks)."""
    depth = np.asarray(depth, dtype=float)
    s = g * depth / (c * c)
    if form == EOS_LINEAR:
        return rho0 * np.exp(s)
    if form == EOS_QUADRATIC:
        return rho0 * (1.0 + s)
    if gamma == 1.0:
        return rho0 * np.exp(s)
    return rho0 * (1.0 + (gamma - 1.0) * s) ** (1.0 / (gamma - 1.0))


def rest_pressure(form: int, rho0: float, c: float, p_b: float, gamma: float) -> float:
    """Pressure of fluid at rest at the reference density."""
    if form == EOS_QUADRATIC:
        return c * c * rho0 / 2.0
    return p_b


__all__ = ["EOS_CODES", "density_of_pressure", "hydrostatic_density", "rest_pressure"]
