"""Point-wise stress rates of the polymer constitutive models (paper eqs. 18-20, PAPER-NOTES).

One function, `mode_stress_rate`, gives d(tau)/dt of one polymer mode from the velocity gradient
L[a, b] = du_a/dx_b and the mode's stress; the SPH engine calls it per particle and per mode,
and `csph rheometry` integrates it in homogeneous flows (csph.physics.homogeneous), so the rheometer tests exactly the code
the simulations run.

Storage. A mode's stress is symmetric and kept as its distinct components:
    3D: (xx, yy, zz, xy, xz, yz)        2D: (xx, yy, xy, zz)
In 2D the out-of-plane tau_zz is kept because the XPP model drives it even in plane flow (its
isotropic term -(G0/lam)(f - 1) I); the momentum equation uses only the first three.

Models (upper-convected derivative, G0 lam = eta_p of the mode):
    dtau/dt = L tau + tau L^T - (f/lam) tau - (G0/lam)(f - 1) I - (alpha/(lam G0)) tau.tau + 2 G0 D
  Oldroyd-B (UCM when the solvent share beta0 = 0): f = 1, alpha = 0.
  XPP (Verbeeten et al. 2001):
    f = (2/r) exp(nu (Lam - 1)) (1 - 1/Lam) + (1/Lam^2) (1 - alpha tr(tau.tau) / (3 G0^2)),
    Lam = sqrt(1 + |tr tau| / (3 G0)),  r = lambda0s / lambda0b,  nu = 2 / q.
  (Eq. 19 as printed squares the 3; PAPER-NOTES gives the form above.)

Mode parameters are rows of a float array: (G0 [Pa], lambda0b [s], r [-], nu [-], alpha [-]).
"""

from __future__ import annotations

import math

import numba as nb

OLDROYD_B = 1
XPP = 2
MODEL_CODES = {"oldroyd_b": OLDROYD_B, "xpp": XPP}

# columns of the mode-parameter array
P_MODULUS, P_RELAXATION, P_RATIO, P_NU, P_ALPHA = range(5)


def stress_components(dim: int) -> int:
    """Stored components of one polymer mode."""
    return 4 if dim == 2 else 6


@nb.njit(cache=True, inline="always")
def stress_tensor(dim, tau):
    """The 3x3 stress tensor of a mode in symmetric storage (tuple of rows)."""
    if dim == 3:
        xx, yy, zz, xy, xz, yz = tau[0], tau[1], tau[2], tau[3], tau[4], tau[5]
    else:
        xx, yy, xy, zz = tau[0], tau[1], tau[2], tau[3]
        xz = 0.0
        yz = 0.0
    return xx, yy, zz, xy, xz, yz


@nb.njit(cache=True)
def xpp_f(xx, yy, zz, xy, xz, yz, modulus, ratio, nu, alpha):
    """The XPP relaxation function f(Lam, tau) (PAPER-NOTES form of eqs. 19-20)."""
    trace = xx + yy + zz
    lam_b = math.sqrt(1.0 + abs(trace) / (3.0 * modulus))  # backbone stretch Lam
    tau_tau = xx * xx + yy * yy + zz * zz + 2.0 * (xy * xy + xz * xz + yz * yz)  # tr(tau . tau)
    return (2.0 / ratio) * math.exp(nu * (lam_b - 1.0)) * (1.0 - 1.0 / lam_b) \
        + (1.0 - alpha * tau_tau / (3.0 * modulus * modulus)) / (lam_b * lam_b)


@nb.njit(cache=True, inline="always")
def xpp_relaxation(xx, yy, zz, xy, xz, yz, params):
    """(k, iso, a) of the XPP relaxation part of the stress rate, -k tau - iso I - a tau.tau, at tau."""
    modulus = params[P_MODULUS]
    lam = params[P_RELAXATION]
    f = xpp_f(xx, yy, zz, xy, xz, yz, modulus, params[P_RATIO], params[P_NU], params[P_ALPHA])
    return f / lam, modulus / lam * (f - 1.0), params[P_ALPHA] / (lam * modulus)


@nb.njit(cache=True, inline="always")
def store_stress(dim, sym, xx, yy, zz, xy, xz, yz):
    """Write a symmetric tensor's distinct entries into a mode's storage (3D or 2D order)."""
    if dim == 3:
        sym[0] = xx
        sym[1] = yy
        sym[2] = zz
        sym[3] = xy
        sym[4] = xz
        sym[5] = yz
    else:
        sym[0] = xx
        sym[1] = yy
        sym[2] = xy
        sym[3] = zz


@nb.njit(cache=True)
def mode_stress_rate(model, dim, grad_u, tau, params, rate):
    """rate = d(tau)/dt of one mode; grad_u[a * dim + b] = du_a/dx_b; tau, rate in symmetric storage."""
    modulus = params[P_MODULUS]
    lam = params[P_RELAXATION]
    xx, yy, zz, xy, xz, yz = stress_tensor(dim, tau)
    # velocity gradient as a 3x3 (zero out of plane in 2D)
    l00 = grad_u[0]
    l01 = grad_u[1]
    if dim == 3:
        l02 = grad_u[2]
        l10 = grad_u[3]
        l11 = grad_u[4]
        l12 = grad_u[5]
        l20 = grad_u[6]
        l21 = grad_u[7]
        l22 = grad_u[8]
    else:
        l02 = 0.0
        l10 = grad_u[2]
        l11 = grad_u[3]
        l12 = 0.0
        l20 = 0.0
        l21 = 0.0
        l22 = 0.0
    # (L tau)_ab = sum_c L_ac tau_cb
    lt00 = l00 * xx + l01 * xy + l02 * xz
    lt01 = l00 * xy + l01 * yy + l02 * yz
    lt02 = l00 * xz + l01 * yz + l02 * zz
    lt10 = l10 * xx + l11 * xy + l12 * xz
    lt11 = l10 * xy + l11 * yy + l12 * yz
    lt12 = l10 * xz + l11 * yz + l12 * zz
    lt20 = l20 * xx + l21 * xy + l22 * xz
    lt21 = l20 * xy + l21 * yy + l22 * yz
    lt22 = l20 * xz + l21 * yz + l22 * zz
    # upper-convected part L tau + (L tau)^T, plus 2 G0 D = G0 (L + L^T)
    r_xx = 2.0 * lt00 + 2.0 * modulus * l00
    r_yy = 2.0 * lt11 + 2.0 * modulus * l11
    r_zz = 2.0 * lt22 + 2.0 * modulus * l22
    r_xy = lt01 + lt10 + modulus * (l01 + l10)
    r_xz = lt02 + lt20 + modulus * (l02 + l20)
    r_yz = lt12 + lt21 + modulus * (l12 + l21)
    if model == XPP:
        k, iso, a = xpp_relaxation(xx, yy, zz, xy, xz, yz, params)
        # (tau . tau) components
        tt_xx = xx * xx + xy * xy + xz * xz
        tt_yy = xy * xy + yy * yy + yz * yz
        tt_zz = xz * xz + yz * yz + zz * zz
        tt_xy = xx * xy + xy * yy + xz * yz
        tt_xz = xx * xz + xy * yz + xz * zz
        tt_yz = xy * xz + yy * yz + yz * zz
        r_xx += -k * xx - iso - a * tt_xx
        r_yy += -k * yy - iso - a * tt_yy
        r_zz += -k * zz - iso - a * tt_zz
        r_xy += -k * xy - a * tt_xy
        r_xz += -k * xz - a * tt_xz
        r_yz += -k * yz - a * tt_yz
    else:
        k = 1.0 / lam
        r_xx -= k * xx
        r_yy -= k * yy
        r_zz -= k * zz
        r_xy -= k * xy
        r_xz -= k * xz
        r_yz -= k * yz
    store_stress(dim, rate, r_xx, r_yy, r_zz, r_xy, r_xz, r_yz)


