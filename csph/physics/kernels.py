"""Wendland quintic C2 kernel in the paper's scaling (paper eq. 14, normalisation per PAPER-NOTES).

W(r, h) = w0 (2 - q)^4 (2 q + 1), q = r / h, support 2h,
w0 = 7 / (64 pi h^2) in 2D and 21 / (256 pi h^3) in 3D (the printed 21 / (2^11 pi h^3)
does not normalise this form; tests/test_passes.py integrates W to 1).

The gradient is written grad_i W_ij = x_ij * F(r) with
F(r) = (1/r) dW/dr = -10 w0 / h^2 (2 - q)^3, so no division by r is needed.
"""

from __future__ import annotations

import math

import numba as nb


@nb.njit(cache=True, inline="always")
def kernel_factor(dim: int, h: float) -> float:
    """Normalisation w0 of the Wendland quintic [1/m^dim]."""
    if dim == 2:
        return 7.0 / (64.0 * math.pi * h * h)
    return 21.0 / (256.0 * math.pi * h * h * h)


@nb.njit(cache=True, inline="always")
def kernel_value(r: float, h: float, w0: float) -> float:
    """W(r, h) [1/m^dim]."""
    q = r / h
    if q >= 2.0:
        return 0.0
    t = 2.0 - q
    return w0 * t * t * t * t * (2.0 * q + 1.0)


@nb.njit(cache=True, inline="always")
def kernel_gradient_factor(r: float, h: float, w0: float) -> float:
    """F(r) = (1/r) dW/dr, so that grad_i W_ij = (x_i - x_j) F [1/m^(dim+2)]."""
    q = r / h
    if q >= 2.0:
        return 0.0
    t = 2.0 - q
    return -10.0 * w0 / (h * h) * t * t * t
