"""Log-conformation form of the polymer constitutive update (Fattal & Kupferman 2004), an option the
paper lacks, for high Weissenberg numbers.

Each mode's conformation c = I + tau/G0 is symmetric positive definite in the exact solution. Advanced
explicitly, tau can drift to a c with a negative eigenvalue where the stress grows steeply (high
Weissenberg numbers, stagnation points, free-surface stretching), after which the stress grows without
bound. The log form advances psi = log(c) instead: c = exp(psi) is positive definite whatever psi is,
and psi varies far more gently than tau where the stress grows exponentially.

The equation for psi follows from the model's own, Dc/Dt = L c + c L^T + R(tau)/G0, where R(tau) is the
relaxation part of the stress rate (csph.physics.rheology, the rate with L = 0). R(tau) is a function
of tau alone (tau, tau.tau and I), so it is diagonal in c's eigenbasis. In that basis (c = Q diag(l) Q^T,
l_i = exp(mu_i), M = Q^T L Q), the derivative of the matrix logarithm (Daleckii-Krein) gives
    (dpsi/dt)_ii = 2 M_ii + R_i / (G0 l_i),
    (dpsi/dt)_ij = (l_j M_ij + l_i M_ji) (mu_j - mu_i) / (l_j - l_i),   i != j,
which is Fattal and Kupferman's Dpsi/Dt = Omega psi - psi Omega + 2 B + e^{-psi} R / G0 written out; the
divided difference (mu_j - mu_i)/(l_j - l_i) is taken in a form that stays exact as l_j -> l_i, so no
threshold on close eigenvalues is needed. Then dpsi/dt = Q (that) Q^T.

psi is stored like tau (3D: xx, yy, zz, xy, xz, yz; 2D: xx, yy, xy, zz). The momentum equation, the walls
(eq. 35), output and the guard keep reading tau = G0 (exp(psi) - I), recomputed after each update.
The 3x3 eigenproblem is solved by cyclic Jacobi rotations (a 2D conformation is block diagonal, and a
rotation whose off-diagonal entry is zero is skipped, so 2D pays one 2x2 rotation per sweep).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from csph.physics.rheology import P_ALPHA, P_MODULUS, P_NU, P_RATIO, P_RELAXATION, XPP, xpp_f
from csph.sph.kinds import FLUID

# particles per chunk of a parallel pass: each chunk allocates its 3x3 work arrays once
CHUNK = 256


@nb.njit(cache=True)
def symmetric_eigen3(a, values, vectors):
    """Eigenvalues `values` (3) and eigenvectors (the columns of `vectors`, 3x3) of the symmetric 3x3
    `a`, which is overwritten; cyclic Jacobi to round-off (quadratic convergence, a few sweeps)."""
    for p in range(3):
        for q in range(3):
            vectors[p, q] = 1.0 if p == q else 0.0
    for _ in range(30):
        off = a[0, 1] * a[0, 1] + a[0, 2] * a[0, 2] + a[1, 2] * a[1, 2]
        diagonal = a[0, 0] * a[0, 0] + a[1, 1] * a[1, 1] + a[2, 2] * a[2, 2]
        # off-diagonal entries below 1e-16 of the diagonal's: converged to round-off
        if off == 0.0 or off <= 1e-32 * diagonal:
            break
        for p in range(2):
            for q in range(p + 1, 3):
                apq = a[p, q]
                if apq == 0.0:
                    continue
                theta = (a[q, q] - a[p, p]) / (2.0 * apq)
                t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(3):
                    akp = a[k, p]
                    akq = a[k, q]
                    a[k, p] = c * akp - s * akq
                    a[k, q] = s * akp + c * akq
                for k in range(3):
                    apk = a[p, k]
                    aqk = a[q, k]
                    a[p, k] = c * apk - s * aqk
                    a[q, k] = s * apk + c * aqk
                for k in range(3):
                    vkp = vectors[k, p]
                    vkq = vectors[k, q]
                    vectors[k, p] = c * vkp - s * vkq
                    vectors[k, q] = s * vkp + c * vkq
                # the rotation annihilates a_pq; set it exactly, so that the sweeps end
                a[p, q] = 0.0
                a[q, p] = 0.0
    for p in range(3):
        values[p] = a[p, p]


@nb.njit(cache=True)
def _load(dim, sym, a):
    """The 3x3 matrix of a symmetric-storage mode (zero xz, yz in 2D)."""
    if dim == 3:
        a[0, 0] = sym[0]
        a[1, 1] = sym[1]
        a[2, 2] = sym[2]
        a[0, 1] = a[1, 0] = sym[3]
        a[0, 2] = a[2, 0] = sym[4]
        a[1, 2] = a[2, 1] = sym[5]
    else:
        a[0, 0] = sym[0]
        a[1, 1] = sym[1]
        a[0, 1] = a[1, 0] = sym[2]
        a[2, 2] = sym[3]
        a[0, 2] = a[2, 0] = 0.0
        a[1, 2] = a[2, 1] = 0.0


@nb.njit(cache=True)
def _store_rotated(dim, vectors, diagonal_basis, sym, shift):
    """sym = Q A Q^T - shift I in symmetric storage, with A given in the eigenbasis (3x3)."""
    for p in range(3):
        for q in range(p, 3):
            v = 0.0
            for k in range(3):
                qpk = vectors[p, k]
                for m in range(3):
                    v += qpk * diagonal_basis[k, m] * vectors[q, m]
            if p == q:
                v -= shift
            if dim == 3:
                if p == q:
                    sym[p] = v
                elif p == 0:
                    sym[2 + q] = v  # xy -> 3, xz -> 4
                else:
                    sym[5] = v
            else:
                if p == q and p < 2:
                    sym[p] = v
                elif p == 2 and q == 2:
                    sym[3] = v
                elif p == 0 and q == 1:
                    sym[2] = v


@nb.njit(cache=True)
def _relaxation_over_conformation(model, params, l0, l1, l2, out):
    """R_i / (G0 l_i) per eigendirection: the relaxation part of the stress rate at tau_i = G0 (l_i - 1),
    divided by G0 l_i (e^{-psi} R / G0 in the eigenbasis)."""
    modulus = params[P_MODULUS]
    lam = params[P_RELAXATION]
    t0 = modulus * (l0 - 1.0)
    t1 = modulus * (l1 - 1.0)
    t2 = modulus * (l2 - 1.0)
    if model == XPP:
        f = xpp_f(t0, t1, t2, 0.0, 0.0, 0.0, modulus, params[P_RATIO], params[P_NU], params[P_ALPHA])
        a = params[P_ALPHA] / (lam * modulus)
        iso = modulus / lam * (f - 1.0)
        k = f / lam
        out[0] = (-k * t0 - iso - a * t0 * t0) / (modulus * l0)
        out[1] = (-k * t1 - iso - a * t1 * t1) / (modulus * l1)
        out[2] = (-k * t2 - iso - a * t2 * t2) / (modulus * l2)
    else:
        # Oldroyd-B: R = -tau / lam, so R / (G0 l) = -(1 - 1/l) / lam
        out[0] = -(1.0 - 1.0 / l0) / lam
        out[1] = -(1.0 - 1.0 / l1) / lam
        out[2] = -(1.0 - 1.0 / l2) / lam


@nb.njit(cache=True)
def _log_divided_difference(mu_i, mu_j):
    """(mu_j - mu_i) / (e^mu_j - e^mu_i), exact also as mu_j -> mu_i (where it tends to e^-mu)."""
    d = mu_j - mu_i
    mean = 0.5 * (mu_i + mu_j)
    if abs(d) < 1e-8:
        return math.exp(-mean) / (1.0 + d * d / 24.0)
    return d / (2.0 * math.exp(mean) * math.sinh(0.5 * d))


@nb.njit(cache=True)
def log_conformation_rate(model, dim, grad_u, psi, params, rate, work, values, relax):
    """rate = d(psi)/dt of one mode (module docstring); grad_u[a * dim + b] = du_a/dx_b.
    work: (3, 3, 3) scratch, values and relax: (3) scratch."""
    a = work[0]
    vectors = work[1]
    rotated = work[2]
    _load(dim, psi, a)
    symmetric_eigen3(a, values, vectors)
    # M = Q^T L Q, into a (no longer needed)
    for p in range(3):
        for q in range(3):
            v = 0.0
            for r in range(dim):
                for s in range(dim):
                    v += vectors[r, p] * grad_u[r * dim + s] * vectors[s, q]
            a[p, q] = v
    l0 = math.exp(values[0])
    l1 = math.exp(values[1])
    l2 = math.exp(values[2])
    _relaxation_over_conformation(model, params, l0, l1, l2, relax)
    lam = (l0, l1, l2)
    for p in range(3):
        rotated[p, p] = 2.0 * a[p, p] + relax[p]
        for q in range(p + 1, 3):
            v = (lam[q] * a[p, q] + lam[p] * a[q, p]) * _log_divided_difference(values[p], values[q])
            rotated[p, q] = v
            rotated[q, p] = v
    _store_rotated(dim, vectors, rotated, rate, 0.0)


@nb.njit(cache=True)
def stress_from_log(dim, psi, modulus, tau, work, values):
    """tau = G0 (exp(psi) - I) of one mode, in symmetric storage."""
    a = work[0]
    vectors = work[1]
    rotated = work[2]
    _load(dim, psi, a)
    symmetric_eigen3(a, values, vectors)
    for p in range(3):
        for q in range(3):
            rotated[p, q] = 0.0
        rotated[p, p] = modulus * math.exp(values[p])
    _store_rotated(dim, vectors, rotated, tau, modulus)


@nb.njit(cache=True)
def log_from_stress(dim, tau, modulus, psi, work, values):
    """psi = log(I + tau/G0) of one mode, in symmetric storage; NaN where I + tau/G0 is not positive
    definite (no conformation has that stress)."""
    a = work[0]
    vectors = work[1]
    rotated = work[2]
    _load(dim, tau, a)
    for p in range(3):
        for q in range(3):
            a[p, q] /= modulus
        a[p, p] += 1.0
    symmetric_eigen3(a, values, vectors)
    for p in range(3):
        for q in range(3):
            rotated[p, q] = 0.0
        rotated[p, p] = math.log(values[p]) if values[p] > 0.0 else math.nan
    _store_rotated(dim, vectors, rotated, psi, 0.0)


@nb.njit(cache=True, parallel=True)
def log_conformation_rates(model, velocity_gradient, log_conformation, params, kind, n_owned, rate):
    """d(psi)/dt of every mode of every fluid particle."""
    dim = int(math.sqrt(velocity_gradient.shape[1]) + 0.5)
    modes = log_conformation.shape[1]
    chunks = (n_owned + CHUNK - 1) // CHUNK
    for chunk in nb.prange(chunks):
        work = np.empty((3, 3, 3))
        values = np.empty(3)
        relax = np.empty(3)
        for i in range(chunk * CHUNK, min(n_owned, (chunk + 1) * CHUNK)):
            if kind[i] != FLUID:
                continue
            for m in range(modes):
                log_conformation_rate(model, dim, velocity_gradient[i], log_conformation[i, m], params[m],
                                      rate[i, m], work, values, relax)


@nb.njit(cache=True, parallel=True)
def polymer_stress_from_log(log_conformation, params, kind, n_owned, polymer_stress):
    """tau = G0 (exp(psi) - I) of every mode of every fluid particle (walls take theirs by eq. 35)."""
    comps = log_conformation.shape[2]
    dim = 3 if comps == 6 else 2
    modes = log_conformation.shape[1]
    chunks = (n_owned + CHUNK - 1) // CHUNK
    for chunk in nb.prange(chunks):
        work = np.empty((3, 3, 3))
        values = np.empty(3)
        for i in range(chunk * CHUNK, min(n_owned, (chunk + 1) * CHUNK)):
            if kind[i] != FLUID:
                continue
            for m in range(modes):
                stress_from_log(dim, log_conformation[i, m], params[m, P_MODULUS], polymer_stress[i, m], work, values)


@nb.njit(cache=True)
def integrate_homogeneous_log(model, grad_u, params, t_end, dt, out_every, tau0):
    """As csph.physics.rheology.integrate_homogeneous (same arguments and result), advancing
    psi = log(I + tau/G0) by classical fourth-order Runge-Kutta; the stress is tau = G0 (exp(psi) - I)."""
    modes = params.shape[0]
    steps = max(1, int(math.ceil(t_end / dt - 1e-9)))
    h = t_end / steps
    samples = steps // out_every + 2
    times = np.zeros(samples)
    stress = np.zeros((samples, modes, 6))
    psi = np.zeros((modes, 6))
    k1 = np.zeros(6)
    k2 = np.zeros(6)
    k3 = np.zeros(6)
    k4 = np.zeros(6)
    trial = np.zeros(6)
    work = np.empty((3, 3, 3))
    values = np.empty(3)
    relax = np.empty(3)
    tau = np.zeros(6)
    for m in range(modes):
        log_from_stress(3, tau0[m], params[m, P_MODULUS], psi[m], work, values)
        for c in range(6):
            stress[0, m, c] = tau0[m, c]
    count = 1
    for step in range(1, steps + 1):
        for m in range(modes):
            p = params[m]
            log_conformation_rate(model, 3, grad_u, psi[m], p, k1, work, values, relax)
            for c in range(6):
                trial[c] = psi[m, c] + 0.5 * h * k1[c]
            log_conformation_rate(model, 3, grad_u, trial, p, k2, work, values, relax)
            for c in range(6):
                trial[c] = psi[m, c] + 0.5 * h * k2[c]
            log_conformation_rate(model, 3, grad_u, trial, p, k3, work, values, relax)
            for c in range(6):
                trial[c] = psi[m, c] + h * k3[c]
            log_conformation_rate(model, 3, grad_u, trial, p, k4, work, values, relax)
            for c in range(6):
                psi[m, c] += h / 6.0 * (k1[c] + 2.0 * k2[c] + 2.0 * k3[c] + k4[c])
        if step % out_every == 0 or step == steps:
            times[count] = step * h
            for m in range(modes):
                stress_from_log(3, psi[m], params[m, P_MODULUS], tau, work, values)
                for c in range(6):
                    stress[count, m, c] = tau[c]
            count += 1
    return times[:count], stress[:count]
