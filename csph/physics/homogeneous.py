"""Homogeneous flows: a constant velocity gradient applied to the polymer modes, integrated with the
same point-wise rates the SPH engine runs (csph.physics.rheology for the direct update, and
csph.physics.log_conformation for the log-conformation one). `csph rheometry` and the tests use it.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from csph.physics.log_conformation import log_conformation_rate, log_from_stress, stress_from_log
from csph.physics.rheology import P_MODULUS, mode_stress_rate


@nb.njit(cache=True, inline="always")
def _rate(log_form, model, grad_u, y, params, out):
    if log_form:
        log_conformation_rate(model, 3, grad_u, y, params, out)
    else:
        mode_stress_rate(model, 3, grad_u, y, params, out)


@nb.njit(cache=True)
def integrate_homogeneous(model, grad_u, params, t_end, dt, out_every, tau0, log_form=False):
    """A homogeneous flow (constant 3D velocity gradient grad_u) from the stresses tau0 (modes, 6) at
    t = 0 to t_end, by classical fourth-order Runge-Kutta with step at most dt, advancing the stress
    itself or (log_form) psi = log(I + tau/G0). Returns (times, stress) with stress of shape
    (samples, modes, 6), sampled at 0, every `out_every` steps and at t_end."""
    modes = params.shape[0]
    steps = max(1, int(math.ceil(t_end / dt - 1e-9)))
    h = t_end / steps
    samples = steps // out_every + 2
    times = np.zeros(samples)
    stress = np.zeros((samples, modes, 6))
    y = tau0.copy()  # what is advanced: tau, or psi
    for m in range(modes):
        if log_form:
            log_from_stress(3, tau0[m], params[m, P_MODULUS], y[m])
        for c in range(6):
            stress[0, m, c] = tau0[m, c]
    k1 = np.zeros(6)
    k2 = np.zeros(6)
    k3 = np.zeros(6)
    k4 = np.zeros(6)
    trial = np.zeros(6)
    tau = np.zeros(6)
    count = 1
    for step in range(1, steps + 1):
        for m in range(modes):
            p = params[m]
            _rate(log_form, model, grad_u, y[m], p, k1)
            for c in range(6):
                trial[c] = y[m, c] + 0.5 * h * k1[c]
            _rate(log_form, model, grad_u, trial, p, k2)
            for c in range(6):
                trial[c] = y[m, c] + 0.5 * h * k2[c]
            _rate(log_form, model, grad_u, trial, p, k3)
            for c in range(6):
                trial[c] = y[m, c] + h * k3[c]
            _rate(log_form, model, grad_u, trial, p, k4)
            for c in range(6):
                y[m, c] += h / 6.0 * (k1[c] + 2.0 * k2[c] + 2.0 * k3[c] + k4[c])
        if step % out_every == 0 or step == steps:
            times[count] = step * h
            for m in range(modes):
                if log_form:
                    stress_from_log(3, y[m], params[m, P_MODULUS], tau)
                else:
                    for c in range(6):
                        tau[c] = y[m, c]
                for c in range(6):
                    stress[count, m, c] = tau[c]
            count += 1
    return times[:count], stress[:count]
