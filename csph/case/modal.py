"""Linear (von Neumann) stability of the time integrators on the viscoelastic modal problem: the check
behind the elastic and solvent step limits of csph.case.derived (docs/stability.md, "The viscoelastic
step limit"). numpy only.

Linearised about rest, a Fourier mode whose discrete Laplacian eigenvalue is -K obeys, for the velocity
u and, per polymer mode m, s_m = (the divergence of that mode's stress) / rho0,

    u'   = -nu_s K u + sum_m s_m
    s_m' = -(G_m / rho0) K u - s_m / lambda_m

(momentum with the solvent viscosity nu_s = beta0 nu0, and the upper-convected Maxwell stress
d tau/dt = G (grad u + grad u^T) - tau / lambda). K runs from 0 to the largest eigenvalue of the
discrete operator, K_max = 2 / (viscous_factor h^2): the calibration of the viscous limit
viscous_factor h^2 / nu, which is the predictor-corrector's bound dt nu K_max <= 2.

Both integrators advance the stress at the same stages as the velocity, so on this linear system one
step is a matrix: the predictor-corrector's I + Z + Z^2 / 2 (Z = dt A), and the extrapolated
midpoint's three-level recursion on (y^n, dt Gamma^{n-1/2}, dt Gamma^{n-3/2}) at a constant step.
A step is stable when the spectral radius of that matrix is at most 1 for every K in [0, K_max].
"""

from __future__ import annotations

import numpy as np

__all__ = ["modal_matrix", "step_matrix", "implicit_step_matrix", "spectral_radius", "largest_stable_step"]


def modal_matrix(k: np.ndarray, nu_s: float, elastic: list[float], relaxation: list[float]) -> np.ndarray:
    """(len(k), 1 + M, 1 + M) matrices A of the modal problem for Laplacian eigenvalues k [1/m^2]:
    solvent viscosity nu_s [m^2/s], elastic[m] = G_m / rho0 [m^2/s^2], relaxation[m] = lambda_m [s]."""
    k = np.atleast_1d(np.asarray(k, dtype=float))
    m = len(elastic)
    a = np.zeros((len(k), 1 + m, 1 + m))
    a[:, 0, 0] = -nu_s * k
    for j, (e, lam) in enumerate(zip(elastic, relaxation)):
        a[:, 0, 1 + j] = 1.0
        a[:, 1 + j, 0] = -e * k
        a[:, 1 + j, 1 + j] = -1.0 / lam
    return a


def step_matrix(a: np.ndarray, dt: float, integrator: str, implicit_solvent: bool = False) -> np.ndarray:
    """One step of `integrator` (time.integrator) on y' = A y, for stacked A, at a constant step dt; with
    `implicit_solvent` (time.viscosity: implicit), the solvent entry A[0, 0] is taken implicitly by the
    implicit-explicit step of implicit_step_matrix."""
    n = a.shape[-1]
    z = dt * a
    eye = np.broadcast_to(np.eye(n), z.shape)
    if implicit_solvent:
        return implicit_step_matrix(a, dt, integrator)
    if integrator == "predictor_corrector":
        return eye + z + z @ z / 2.0
    if integrator != "extrapolated_midpoint":
        raise ValueError(f"unknown integrator {integrator!r}")
    # y^{n+1/2} = y^n + dt/2 (3/2 Gamma^{n-1/2} - 1/2 Gamma^{n-3/2}) (r = 1/2 at a constant step),
    # y^{n+1} = y^n + dt A y^{n+1/2}, Gamma^{n+1/2} = A y^{n+1/2}
    zero = np.zeros_like(z)
    half = np.concatenate([eye, 0.75 * eye, -0.25 * eye], axis=-1)
    top = np.concatenate([eye, zero, zero], axis=-1) + z @ half
    bottom = np.concatenate([zero, eye, zero], axis=-1)
    return np.concatenate([top, z @ half, bottom], axis=-2)


def implicit_step_matrix(a: np.ndarray, dt: float, integrator: str) -> np.ndarray:
    """One step of the implicit-explicit scheme of csph.engine.integrator on y' = A y: A = A_I + A_E, the
    implicit part A_I the solvent entry A[0, 0], the explicit part A_E the rest, stages at 0, 1/2 and 1:

        Y2 = y^n + dt/2 E^n + dt/4 A_I (y^n + Y2)
        y^{n+1} = y^n + dt A_E Y2 + dt/3 A_I (y^n + Y2 + y^{n+1})

    E^n is A_E y^n (predictor_corrector) or the extrapolation 3/2 A_E Y2^{n-1} - 1/2 A_E Y2^{n-2} of the
    last two midpoints (extrapolated_midpoint, whose state is then (y^n, dt A_E Y2^{n-1}, dt A_E Y2^{n-2}))."""
    n = a.shape[-1]
    ai = np.zeros_like(a)
    ai[..., 0, 0] = a[..., 0, 0]
    ae = a - ai
    eye = np.broadcast_to(np.eye(n), a.shape)
    s2 = np.linalg.inv(eye - 0.25 * dt * ai)
    s3 = np.linalg.inv(eye - dt / 3.0 * ai)
    zi = dt * ai
    ze = dt * ae
    if integrator == "predictor_corrector":
        y2 = s2 @ (eye + 0.5 * ze + 0.25 * zi)
        return s3 @ (eye + zi / 3.0 + (ze + zi / 3.0) @ y2)
    if integrator != "extrapolated_midpoint":
        raise ValueError(f"unknown integrator {integrator!r}")
    # y2 = s2 [(I + zi/4) y^n + 1/2 (3/2 g1 - 1/2 g2)], g = dt A_E Y2 of the last two midpoints
    zero = np.zeros_like(a)
    y2 = np.concatenate([s2 @ (eye + 0.25 * zi), 0.75 * s2, -0.25 * s2], axis=-1)
    top = s3 @ (np.concatenate([eye + zi / 3.0, zero, zero], axis=-1) + (ze + zi / 3.0) @ y2)
    return np.concatenate([top, ze @ y2, np.concatenate([zero, eye, zero], axis=-1)], axis=-2)


def spectral_radius(dt: float, k_max: float, nu_s: float, elastic: list[float], relaxation: list[float],
                    integrator: str, samples: int = 801, implicit_solvent: bool = False) -> float:
    """Largest |eigenvalue| of one step over K in [0, k_max] (samples points, and k_max itself)."""
    k = np.linspace(0.0, k_max, samples)
    g = step_matrix(modal_matrix(k, nu_s, elastic, relaxation), dt, integrator, implicit_solvent)
    return float(np.abs(np.linalg.eigvals(g)).max())


def largest_stable_step(k_max: float, nu_s: float, elastic: list[float], relaxation: list[float],
                        integrator: str, samples: int = 801, iterations: int = 48,
                        implicit_solvent: bool = False) -> float:
    """The largest dt [s] with spectral_radius <= 1 (bisection on a log scale; the stable steps form an
    interval from 0 on this problem)."""
    # the explicit rates bound the step from above; an implicit solvent sets no bound of its own and damps
    # the elastic wave, whose bound then lies far above its frequency's inverse
    if implicit_solvent:
        rates = [1.0 / lam for lam in relaxation] + [0.1 * np.sqrt(e * k_max) for e in elastic]
    else:
        rates = [nu_s * k_max] + [1.0 / lam for lam in relaxation] + [np.sqrt(e * k_max) for e in elastic]
    hi = 10.0 / max(rates)
    lo = hi * 1e-8
    for _ in range(iterations):
        mid = np.sqrt(lo * hi)
        if spectral_radius(mid, k_max, nu_s, elastic, relaxation, integrator, samples,
                           implicit_solvent) <= 1.0 + 1e-12:
            lo = mid
        else:
            hi = mid
    return lo
