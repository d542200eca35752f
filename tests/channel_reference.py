"""An independent 1D reference for start-up channel flow of a viscoelastic fluid (tests only).

Plane Poiseuille flow between plates at y = 0 and y = L driven from rest by a body force F: by
symmetry u = u(y, t) and the polymer stress depends on y and t only, so
    rho du/dt = rho F + eta_s d2u/dy2 + d tau_xy / dy,
and every mode's stress obeys the model's point-wise law with L = [[0, du/dy, 0], [0, 0, 0], [0, 0, 0]].
Second-order finite differences on a staggered grid (u at cell centres, stress at cell faces with
du/dy there), integrated by scipy's Radau; the XPP and Giesekus laws are written here on full 3x3
tensors, apart from csph's code.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp


def xpp_rate(tau, grad, g0, lam, r, nu, alpha, oldroyd_b=False):
    """d tau/dt for stacked 3x3 tensors tau (n, 3, 3) under velocity gradients grad (n, 3, 3);
    with oldroyd_b, f = 1 and alpha = 0."""
    eye = np.eye(3)
    tt = tau @ tau
    if oldroyd_b:
        f = np.ones(len(tau))
        alpha = 0.0
    else:
        trace = np.trace(tau, axis1=1, axis2=2)
        Lam = np.sqrt(1 + np.abs(trace) / (3 * g0))
        f = 2 / r * np.exp(nu * (Lam - 1)) * (1 - 1 / Lam) + (1 - alpha * np.trace(tt, axis1=1, axis2=2) / (3 * g0**2)) / Lam**2
    D = 0.5 * (grad + np.transpose(grad, (0, 2, 1)))
    return (grad @ tau + tau @ np.transpose(grad, (0, 2, 1)) - (f / lam)[:, None, None] * tau
            - (g0 / lam * (f - 1))[:, None, None] * eye - alpha / (lam * g0) * tt + 2 * g0 * D)


def giesekus_rate(tau, grad, g0, lam, alpha, *unused):
    """d tau/dt of the Giesekus law lam tau^del + tau + (alpha lam / eta_p) tau.tau = 2 eta_p D, eta_p = g0 lam,
    for stacked 3x3 tensors tau (n, 3, 3) under velocity gradients grad (n, 3, 3)."""
    eta_p = g0 * lam
    grad_t = np.transpose(grad, (0, 2, 1))
    return grad @ tau + tau @ grad_t - (tau + alpha * lam / eta_p * (tau @ tau) - eta_p * (grad + grad_t)) / lam


def channel_startup(times, L, rho, eta_s, F, modes, cells=200, oldroyd_b=False, rate=None, sparse=False):
    """Velocity at cell centres y_k = (k + 1/2) L / cells at the given times; modes are rows
    (G0, lambda0b, r, nu, alpha) of XPP modes (alpha = 0 and a huge r give Oldroyd-B-like modes
    only approximately; use it for XPP), or the rows of the law `rate(tau, grad, *row)` when given
    (giesekus_rate: rows (G0, lambda, alpha, ...)). sparse: give Radau the Jacobian's sparsity (each face's
    stress couples to itself and the two cells beside it), which makes the solve many times faster."""
    dy = L / cells
    y = (np.arange(cells) + 0.5) * dy
    n_faces = cells + 1
    n_modes = len(modes)

    def unpack(state):
        u = state[:cells]
        tau = state[cells:].reshape(n_modes, n_faces, 3, 3)
        return u, tau

    def rhs(t, state):
        u, tau = unpack(state)
        # du/dy at faces, with u = 0 on the plates (ghost values -u mirror the first cell)
        padded = np.concatenate([[-u[0]], u, [-u[-1]]])
        dudy = (padded[1:] - padded[:-1]) / dy
        grad = np.zeros((n_faces, 3, 3))
        grad[:, 0, 1] = dudy
        total_xy = tau[:, :, 0, 1].sum(axis=0)
        d2u = (padded[2:] - 2 * padded[1:-1] + padded[:-2]) / dy**2
        du = F + (eta_s * d2u + (total_xy[1:] - total_xy[:-1]) / dy) / rho
        if rate is None:
            dtau = np.stack([xpp_rate(tau[m], grad, *modes[m], oldroyd_b=oldroyd_b) for m in range(n_modes)])
        else:
            dtau = np.stack([rate(tau[m], grad, *modes[m]) for m in range(n_modes)])
        return np.concatenate([du, dtau.ravel()])

    state0 = np.zeros(cells + n_modes * n_faces * 9)
    options = {}
    if sparse:
        from scipy.sparse import lil_matrix

        n = len(state0)
        pattern = lil_matrix((n, n), dtype=bool)
        for k in range(cells):
            for j in (k - 1, k, k + 1):  # the viscous term
                if 0 <= j < cells:
                    pattern[k, j] = True
        for m in range(n_modes):
            for f in range(n_faces):
                rows = cells + (m * n_faces + f) * 9 + np.arange(9)
                for r in rows:
                    pattern[r, rows] = True  # the face's own stress
                    for k in (f - 1, f):  # du/dy there
                        if 0 <= k < cells:
                            pattern[r, k] = True
                for k in (f - 1, f):  # the cells the face's shear stress pushes
                    if 0 <= k < cells:
                        pattern[k, rows[1]] = True
        options["jac_sparsity"] = pattern.tocsr()
    sol = solve_ivp(rhs, (0, times[-1]), state0, method="Radau", t_eval=times, rtol=1e-7, atol=1e-12, **options)
    assert sol.success, sol.message
    return y, sol.y[:cells].T
