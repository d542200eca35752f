"""Log-conformation form of the polymer constitutive update (Fattal & Kupferman 2004), an option the
paper lacks, for high Weissenberg numbers.

Each mode's conformation c = I + tau/G0 is symmetric positive definite in the exact solution. Advanced
explicitly, tau can drift to a c with a negative eigenvalue where the stress grows steeply (high
Weissenberg numbers, stagnation points, free-surface stretching), after which the stress grows without
bound. The log form advances psi = log(c) instead: c = exp(psi) is positive definite whatever psi is,
and psi varies far more gently than tau where the stress grows exponentially.

The equation for psi follows from the model's own, Dc/Dt = L c + c L^T + R(tau)/G0, where R(tau) is the
relaxation part of the stress rate (the model's term, csph.physics.models). R(tau) is a function
of tau alone (tau, tau.tau and I), so it is diagonal in c's eigenbasis. In that basis (c = Q diag(l) Q^T,
l_i = exp(mu_i), M = Q^T L Q), the derivative of the matrix logarithm (Daleckii-Krein) gives
    (dpsi/dt)_ii = 2 M_ii + R_i / (G0 l_i),
    (dpsi/dt)_ij = (l_j M_ij + l_i M_ji) (mu_j - mu_i) / (l_j - l_i),   i != j,
which is Fattal and Kupferman's Dpsi/Dt = Omega psi - psi Omega + 2 B + e^{-psi} R / G0 written out; the
divided difference (mu_j - mu_i)/(l_j - l_i) is taken in a form that stays exact as l_j -> l_i, so no
threshold on close eigenvalues is needed. Then dpsi/dt = Q (that) Q^T.

psi is stored like tau (3D: xx, yy, zz, xy, xz, yz; 2D: xx, yy, xy, zz). The momentum equation, the walls
(eq. 35), output and the guard keep reading tau = G0 (exp(psi) - I), recomputed after each update.
The 3x3 eigenproblem is solved by cyclic Jacobi rotations, in scalars (a 2D conformation is block
diagonal, and a rotation whose off-diagonal entry is zero is skipped, so 2D pays one rotation).
"""

from __future__ import annotations

import math

import numba as nb

from csph.physics.models.base import P_MODULUS
from csph.physics.models.kernels import conformation_relaxation
from csph.physics.rheology import store_stress, stress_tensor


@nb.njit(cache=True, inline="always")
def _rotation(app, aqq, apq):
    """tan, cos and sin of the Jacobi rotation that annihilates a_pq (Numerical Recipes' stable form)."""
    theta = (aqq - app) / (2.0 * apq)
    t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
    if theta < 0.0:
        t = -t
    c = 1.0 / math.sqrt(t * t + 1.0)
    return t, c, t * c


@nb.njit(cache=True)
def eigen_sym3(a00, a11, a22, a01, a02, a12):
    """Eigenvalues (w0, w1, w2) and eigenvectors (the columns of the 3x3 v, row by row) of a symmetric
    3x3 matrix given by its distinct entries: cyclic Jacobi to round-off, 4 or 5 sweeps, in scalars (small
    arrays cost numba more than the arithmetic)."""
    v00 = 1.0
    v01 = 0.0
    v02 = 0.0
    v10 = 0.0
    v11 = 1.0
    v12 = 0.0
    v20 = 0.0
    v21 = 0.0
    v22 = 1.0
    for _ in range(30):
        off = a01 * a01 + a02 * a02 + a12 * a12
        # off-diagonal entries below 1e-16 of the diagonal's: converged to round-off
        if off == 0.0 or off <= 1e-32 * (a00 * a00 + a11 * a11 + a22 * a22):
            break
        if a01 != 0.0:  # pair (0, 1); the third row is 2
            t, c, s = _rotation(a00, a11, a01)
            a00 -= t * a01
            a11 += t * a01
            a01 = 0.0
            a02, a12 = c * a02 - s * a12, s * a02 + c * a12
            v00, v01 = c * v00 - s * v01, s * v00 + c * v01
            v10, v11 = c * v10 - s * v11, s * v10 + c * v11
            v20, v21 = c * v20 - s * v21, s * v20 + c * v21
        if a02 != 0.0:  # pair (0, 2); the third row is 1
            t, c, s = _rotation(a00, a22, a02)
            a00 -= t * a02
            a22 += t * a02
            a02 = 0.0
            a01, a12 = c * a01 - s * a12, s * a01 + c * a12
            v00, v02 = c * v00 - s * v02, s * v00 + c * v02
            v10, v12 = c * v10 - s * v12, s * v10 + c * v12
            v20, v22 = c * v20 - s * v22, s * v20 + c * v22
        if a12 != 0.0:  # pair (1, 2); the third row is 0
            t, c, s = _rotation(a11, a22, a12)
            a11 -= t * a12
            a22 += t * a12
            a12 = 0.0
            a01, a02 = c * a01 - s * a02, s * a01 + c * a02
            v01, v02 = c * v01 - s * v02, s * v01 + c * v02
            v11, v12 = c * v11 - s * v12, s * v11 + c * v12
            v21, v22 = c * v21 - s * v22, s * v21 + c * v22
    return a00, a11, a22, v00, v01, v02, v10, v11, v12, v20, v21, v22


@nb.njit(cache=True)
def symmetric_eigen3(a, values, vectors):
    """Eigenvalues `values` (3) and eigenvectors (the columns of `vectors`, 3x3) of the symmetric 3x3
    array `a` (eigen_sym3 on arrays, for tests and tools)."""
    w0, w1, w2, v00, v01, v02, v10, v11, v12, v20, v21, v22 = eigen_sym3(
        a[0, 0], a[1, 1], a[2, 2], a[0, 1], a[0, 2], a[1, 2])
    values[0] = w0
    values[1] = w1
    values[2] = w2
    vectors[0, 0] = v00
    vectors[0, 1] = v01
    vectors[0, 2] = v02
    vectors[1, 0] = v10
    vectors[1, 1] = v11
    vectors[1, 2] = v12
    vectors[2, 0] = v20
    vectors[2, 1] = v21
    vectors[2, 2] = v22


@nb.njit(cache=True, inline="always")
def _rotate_back(v00, v01, v02, v10, v11, v12, v20, v21, v22, d00, d11, d22, d01, d02, d12):
    """The distinct entries (xx, yy, zz, xy, xz, yz) of Q D Q^T, D symmetric, Q = v (columns the basis)."""
    # Q D, row by row
    q00 = v00 * d00 + v01 * d01 + v02 * d02
    q01 = v00 * d01 + v01 * d11 + v02 * d12
    q02 = v00 * d02 + v01 * d12 + v02 * d22
    q10 = v10 * d00 + v11 * d01 + v12 * d02
    q11 = v10 * d01 + v11 * d11 + v12 * d12
    q12 = v10 * d02 + v11 * d12 + v12 * d22
    q20 = v20 * d00 + v21 * d01 + v22 * d02
    q21 = v20 * d01 + v21 * d11 + v22 * d12
    q22 = v20 * d02 + v21 * d12 + v22 * d22
    return (q00 * v00 + q01 * v01 + q02 * v02,
            q10 * v10 + q11 * v11 + q12 * v12,
            q20 * v20 + q21 * v21 + q22 * v22,
            q00 * v10 + q01 * v11 + q02 * v12,
            q00 * v20 + q01 * v21 + q02 * v22,
            q10 * v20 + q11 * v21 + q12 * v22)


@nb.njit(cache=True, inline="always")
def _log_divided_difference(mu_i, mu_j):
    """(mu_j - mu_i) / (e^mu_j - e^mu_i), exact also as mu_j -> mu_i (where it tends to e^-mu)."""
    d = mu_j - mu_i
    mean = 0.5 * (mu_i + mu_j)
    if abs(d) < 1e-8:
        return math.exp(-mean) / (1.0 + d * d / 24.0)
    return d / (2.0 * math.exp(mean) * math.sinh(0.5 * d))


@nb.njit(cache=True)
def log_conformation_rate(model, dim, grad_u, psi, params, rate):
    """rate = d(psi)/dt of one mode (module docstring); grad_u[a * dim + b] = du_a/dx_b."""
    xx, yy, zz, xy, xz, yz = stress_tensor(dim, psi)
    mu0, mu1, mu2, v00, v01, v02, v10, v11, v12, v20, v21, v22 = eigen_sym3(xx, yy, zz, xy, xz, yz)
    # the velocity gradient as a 3x3 (zero out of plane in 2D)
    if dim == 3:
        g00, g01, g02 = grad_u[0], grad_u[1], grad_u[2]
        g10, g11, g12 = grad_u[3], grad_u[4], grad_u[5]
        g20, g21, g22 = grad_u[6], grad_u[7], grad_u[8]
    else:
        g00, g01, g02 = grad_u[0], grad_u[1], 0.0
        g10, g11, g12 = grad_u[2], grad_u[3], 0.0
        g20, g21, g22 = 0.0, 0.0, 0.0
    # L Q, then M = Q^T (L Q)
    p00 = g00 * v00 + g01 * v10 + g02 * v20
    p01 = g00 * v01 + g01 * v11 + g02 * v21
    p02 = g00 * v02 + g01 * v12 + g02 * v22
    p10 = g10 * v00 + g11 * v10 + g12 * v20
    p11 = g10 * v01 + g11 * v11 + g12 * v21
    p12 = g10 * v02 + g11 * v12 + g12 * v22
    p20 = g20 * v00 + g21 * v10 + g22 * v20
    p21 = g20 * v01 + g21 * v11 + g22 * v21
    p22 = g20 * v02 + g21 * v12 + g22 * v22
    m00 = v00 * p00 + v10 * p10 + v20 * p20
    m11 = v01 * p01 + v11 * p11 + v21 * p21
    m22 = v02 * p02 + v12 * p12 + v22 * p22
    m01 = v00 * p01 + v10 * p11 + v20 * p21
    m10 = v01 * p00 + v11 * p10 + v21 * p20
    m02 = v00 * p02 + v10 * p12 + v20 * p22
    m20 = v02 * p00 + v12 * p10 + v22 * p20
    m12 = v01 * p02 + v11 * p12 + v21 * p22
    m21 = v02 * p01 + v12 * p11 + v22 * p21
    l0 = math.exp(mu0)
    l1 = math.exp(mu1)
    l2 = math.exp(mu2)
    r0, r1, r2 = conformation_relaxation(model, l0, l1, l2, params)  # R_i / (G0 l_i), the model's term
    d01 = (l1 * m01 + l0 * m10) * _log_divided_difference(mu0, mu1)
    d02 = (l2 * m02 + l0 * m20) * _log_divided_difference(mu0, mu2)
    d12 = (l2 * m12 + l1 * m21) * _log_divided_difference(mu1, mu2)
    rxx, ryy, rzz, rxy, rxz, ryz = _rotate_back(v00, v01, v02, v10, v11, v12, v20, v21, v22,
                                                2.0 * m00 + r0, 2.0 * m11 + r1, 2.0 * m22 + r2, d01, d02, d12)
    store_stress(dim, rate, rxx, ryy, rzz, rxy, rxz, ryz)


@nb.njit(cache=True)
def stress_from_log(dim, psi, modulus, tau):
    """tau = G0 (exp(psi) - I) of one mode, in symmetric storage."""
    xx, yy, zz, xy, xz, yz = stress_tensor(dim, psi)
    mu0, mu1, mu2, v00, v01, v02, v10, v11, v12, v20, v21, v22 = eigen_sym3(xx, yy, zz, xy, xz, yz)
    txx, tyy, tzz, txy, txz, tyz = _rotate_back(v00, v01, v02, v10, v11, v12, v20, v21, v22,
                                                modulus * math.exp(mu0), modulus * math.exp(mu1),
                                                modulus * math.exp(mu2), 0.0, 0.0, 0.0)
    store_stress(dim, tau, txx - modulus, tyy - modulus, tzz - modulus, txy, txz, tyz)


@nb.njit(cache=True)
def log_from_stress(dim, tau, modulus, psi):
    """psi = log(I + tau/G0) of one mode, in symmetric storage; NaN where I + tau/G0 is not positive
    definite (no conformation has that stress)."""
    xx, yy, zz, xy, xz, yz = stress_tensor(dim, tau)
    g = 1.0 / modulus
    l0, l1, l2, v00, v01, v02, v10, v11, v12, v20, v21, v22 = eigen_sym3(
        1.0 + g * xx, 1.0 + g * yy, 1.0 + g * zz, g * xy, g * xz, g * yz)
    m0 = math.log(l0) if l0 > 0.0 else math.nan
    m1 = math.log(l1) if l1 > 0.0 else math.nan
    m2 = math.log(l2) if l2 > 0.0 else math.nan
    pxx, pyy, pzz, pxy, pxz, pyz = _rotate_back(v00, v01, v02, v10, v11, v12, v20, v21, v22,
                                                m0, m1, m2, 0.0, 0.0, 0.0)
    store_stress(dim, psi, pxx, pyy, pzz, pxy, pxz, pyz)
