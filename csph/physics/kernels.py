"""Wendland quintic C2 kernel in the paper's scaling (paper eq. 14, normalised to integrate to one).

W(r, h) = w0 (2 - q)^4 (2 q + 1), q = r / h, support 2h,
w0 = 7 / (64 pi h^2) in 2D and 21 / (256 pi h^3) in 3D (the printed 21 / (2^11 pi h^3)
does not normalise this form; tests/test_passes.py integrates W to 1).

The gradient is written grad_i W_ij = x_ij * F(r) with
F(r) = (1/r) dW/dr = -10 w0 / h^2 (2 - q)^3, so no division by r is needed.

The pair loops (csph.sph) evaluate the kernel branch-free, from the clamped distance to the support's
edge t = max(2 - q, 0): W = `kernel_value_of(t, q, w0)` and F = `gradient_factor_of(t, gradient_scale)`
vanish beyond the support without a data-dependent branch, so the loops vectorise.
"""

from __future__ import annotations

import math

import numba as nb

# w0 h^dim: the numbers are folded once, so that every loop's w0 is the same to the last bit
_NORMALISATION_2D = 7.0 / (64.0 * math.pi)
_NORMALISATION_3D = 21.0 / (256.0 * math.pi)


@nb.njit(cache=True, inline="always")
def kernel_factor(dim: int, h: float) -> float:
    """Normalisation w0 of the Wendland quintic [1/m^dim]."""
    if dim == 2:
        return _NORMALISATION_2D / (h * h)
    return _NORMALISATION_3D / (h * h * h)


@nb.njit(cache=True, inline="always")
def gradient_scale(w0: float, h: float) -> float:
    """-10 w0 / h^2, so that F = gradient_scale (2 - q)^3 [1/m^(dim+2)]."""
    return -10.0 * w0 / (h * h)


@nb.njit(cache=True, inline="always")
def support_gap(q: float) -> float:
    """t = 2 - q clamped at zero: the distance to the support's edge in units of h, zero outside it."""
    return max(2.0 - q, 0.0)


@nb.njit(cache=True, inline="always")
def kernel_value_of(t: float, q: float, w0: float) -> float:
    """W from t = support_gap(q) [1/m^dim]."""
    return w0 * t * t * t * t * (2.0 * q + 1.0)


@nb.njit(cache=True, inline="always")
def gradient_factor_of(t: float, scale: float) -> float:
    """F(r) = (1/r) dW/dr from t = support_gap(q) and scale = gradient_scale(w0, h) [1/m^(dim+2)]."""
    return scale * t * t * t


@nb.njit(cache=True, inline="always")
def kernel_value(r: float, h: float, w0: float) -> float:
    """W(r, h) [1/m^dim]."""
    q = r / h
    return kernel_value_of(support_gap(q), q, w0)


@nb.njit(cache=True, inline="always")
def kernel_gradient_factor(r: float, h: float, w0: float) -> float:
    """F(r) = (1/r) dW/dr, so that grad_i W_ij = (x_i - x_j) F [1/m^(dim+2)]."""
    return gradient_factor_of(support_gap(r / h), gradient_scale(w0, h))
