"""Point-wise stress rates of the polymer constitutive models (paper eqs. 18-20, with eq. 19's factor 3
as the XPP model has it, not squared as printed: csph.physics.models.xpp).

One function, `mode_stress_rate`, gives d(tau)/dt of one polymer mode from the velocity gradient
L[a, b] = du_a/dx_b and the mode's stress; the SPH engine calls it per particle and per mode,
and `csph rheometry` integrates it in homogeneous flows (csph.physics.homogeneous), so the rheometer tests exactly the code
the simulations run.

Storage. A mode's stress is symmetric and kept as its distinct components:
    3D: (xx, yy, zz, xy, xz, yz)        2D: (xx, yy, xy, zz)
In 2D the out-of-plane tau_zz is kept because the XPP model drives it even in plane flow (its
isotropic term -(G0/lam)(f - 1) I); the momentum equation uses only the first three.

The rate is the upper-convected derivative plus 2 G0 D, shared by every model, plus the model's
relaxation term R(tau) (csph.physics.models, one module per model; csph.physics.models.kernels picks
it by the model code):
    dtau/dt = L tau + tau L^T + 2 G0 D + R(tau),
e.g. R = -tau/lam for Oldroyd-B (UCM when the solvent share beta0 = 0).

Mode parameters are rows of a float array, (G0 [Pa], lambda [s], then the model's own parameters)
(csph.physics.models.base).
"""

from __future__ import annotations

import numba as nb

from csph.physics.models import MODEL_CODES, oldroyd_b, xpp  # noqa: F401 (MODEL_CODES: re-exported)
from csph.physics.models.base import P_MODULUS, P_RELAXATION  # noqa: F401 (re-exported)
from csph.physics.models.kernels import stress_relaxation

OLDROYD_B = oldroyd_b.CODE
XPP = xpp.CODE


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
    # the model's relaxation term
    q_xx, q_yy, q_zz, q_xy, q_xz, q_yz = stress_relaxation(model, xx, yy, zz, xy, xz, yz, params)
    r_xx += q_xx
    r_yy += q_yy
    r_zz += q_zz
    r_xy += q_xy
    r_xz += q_xz
    r_yz += q_yz
    store_stress(dim, rate, r_xx, r_yy, r_zz, r_xy, r_xz, r_yz)


