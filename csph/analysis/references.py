"""Analytic and experimental references the validation compares with (docs/validation.md)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from csph.sph.kinds import FLUID


def poiseuille_startup(y, t, L, nu, F, terms=200):
    """Start-up plane Poiseuille flow between plates at y = 0 and y = L (Morris et al. 1997,
    whose printed series has its sign reversed; here the series is subtracted from the steady profile, so that
    u = 0 at t = 0)."""
    y = np.asarray(y, dtype=float)
    u = F / (2 * nu) * y * (L - y)
    for n in range(terms):
        k = 2 * n + 1
        u -= 4 * F * L**2 / (nu * np.pi**3 * k**3) * np.sin(np.pi * y * k / L) * np.exp(-(k**2) * np.pi**2 * nu * t / L**2)
    return u


def couette_startup(y, t, L, nu, U, terms=400):
    """Start-up plane Couette flow: fluid at rest between a resting plate (y = 0) and one that starts at U
    (y = L) at t = 0 (the Fourier series of the diffusing linear profile)."""
    y = np.asarray(y, dtype=float)
    u = U * y / L
    for n in range(1, terms):
        u = u + 2 * U * (-1) ** n / (n * np.pi) * np.sin(n * np.pi * y / L) * np.exp(-(n * np.pi) ** 2 * nu * t / L**2)
    return u


def fitted_time_origin(curve, data, shifts):
    """(largest relative error, shift) of the shift dT of an experiment's time origin, among `shifts`, that
    brings a simulated curve (T, Z) closest to the measured points (T, Z): Z_sim(T - dT) against Z(T)."""
    fits = []
    for shift in shifts:
        errors = (np.interp(data[:, 0] - shift, curve[:, 0], curve[:, 1]) - data[:, 1]) / data[:, 1]
        fits.append((float(np.abs(errors).max()), float(shift), errors))
    worst, shift, errors = min(fits, key=lambda f: f[0])
    return worst, shift, errors


def taylor_green_decay_rate(nu, L):
    """Velocity amplitude of the 2D Taylor-Green vortex decays as exp(-rate t)."""
    return 8 * np.pi**2 * nu / L**2


def surge_front_data(path: Path | None = None, sets=("MM_a2.25in", "MM_a1.125in", "KO1996")):
    """Martin & Moyce (1952) and Koshizuka & Oka (1996) surge-front points (T, Z) by set."""
    if path is None:
        path = Path(__file__).resolve().parent / "data" / "dam_break_surge_front.csv"
    out = {}
    with open(path) as f:
        rows = [r for r in csv.reader(line for line in f if not line.startswith("#"))]
    for name, T, Z in rows[1:]:
        if name in sets:
            out.setdefault(name, []).append((float(T), float(Z)))
    return {k: np.asarray(v) for k, v in out.items()}


def surge_front(position, kind, spacing):
    """Leading edge of the fluid along x: the furthest fluid particle plus half a spacing [m]."""
    return float(position[kind == FLUID, 0].max()) + 0.5 * spacing


def oldroyd_b_poiseuille_startup(y, t, L, nu0, beta0, lam, F, density=1000.0, terms=400):
    """Start-up plane Poiseuille flow of an Oldroyd-B fluid between plates at y = 0 and y = L, driven
    from rest by a body force F (Waters & King 1970; Xu et al. 2012 use it for SPH).

    Written as its Fourier series: u = sum_n a_n(t) sin(k_n y), tau_xy = sum_n b_n(t) cos(k_n y),
    k_n = n pi / L over odd n, where each mode obeys the linear pair
        a_n' = F_n - beta0 nu0 k_n^2 a_n - k_n b_n / rho,   lam b_n' = -b_n + (1 - beta0) rho nu0 k_n a_n,
    F_n = 4 F / (n pi), from rest; solved exactly with the 2x2 matrix exponential. The velocity does not
    depend on the density; the stress does (it is per unit volume)."""
    y = np.asarray(y, dtype=float)
    u = np.zeros_like(y)
    eta_p_over_rho = (1.0 - beta0) * nu0
    for n in range(1, 2 * terms, 2):
        k = n * np.pi / L
        # x = (a, b / rho): x' = A x + c
        A = np.array([[-beta0 * nu0 * k * k, -k], [eta_p_over_rho * k / lam, -1.0 / lam]])
        c = np.array([4.0 * F / (n * np.pi), 0.0])
        # e^{At} from the eigenvalues mu = s +- q (both with negative real part, so nothing overflows)
        s = 0.5 * np.trace(A)
        q = np.sqrt(complex(s * s - np.linalg.det(A)))
        eye = np.eye(2)
        if abs(q) * t < 1e-7:
            expm = np.exp(s * t) * (eye + t * (A - s * eye))
        else:
            mu_plus, mu_minus = s + q, s - q
            expm = (np.exp(mu_plus * t) * (A - mu_minus * eye) - np.exp(mu_minus * t) * (A - mu_plus * eye)) / (2 * q)
        x = np.linalg.solve(A, (expm.real - np.eye(2)) @ c)
        u += x[0] * np.sin(k * y)
    return u


def ellipsoid_drop(semi_axes, rates, t, steps=20000):
    """Semi-axes a_i(t) of a free inviscid drop with the linear velocity u_i = A_i x_i (Monaghan 1994;
    docs/validation.md): dA_i/dt = -A_i^2 + Lam / a_i^2, da_i/dt = A_i a_i, Lam = sum A_j^2 / sum a_j^-2
    (sum A_i = 0 and the volume are kept). Classical RK4 with `steps` steps."""
    a = np.asarray(semi_axes, dtype=float).copy()
    A = np.asarray(rates, dtype=float).copy()

    def rhs(a, A):
        lam = (A**2).sum() / (a**-2.0).sum()
        return A * a, -(A**2) + lam / a**2

    h = t / steps
    for _ in range(steps):
        k1 = rhs(a, A)
        k2 = rhs(a + 0.5 * h * k1[0], A + 0.5 * h * k1[1])
        k3 = rhs(a + 0.5 * h * k2[0], A + 0.5 * h * k2[1])
        k4 = rhs(a + h * k3[0], A + h * k3[1])
        a = a + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        A = A + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return a


def drop_semi_axes(position, mass):
    """Semi-axes of a uniform ellipse (2D) or ellipsoid (3D) from the particles' second moments about
    their centre of mass: <x_i^2> = a_i^2 / 4 in 2D and a_i^2 / 5 in 3D (principal axes along x, y, z)."""
    dim = position.shape[1]
    centre = (mass[:, None] * position).sum(axis=0) / mass.sum()
    second = (mass[:, None] * (position - centre) ** 2).sum(axis=0) / mass.sum()
    return np.sqrt((dim + 2) * second)


def drop_surface_roughness(position, mass, spacing, sectors=72):
    """Roughness of a drop's surface in particle spacings: the RMS over angular sectors of how far
    the outermost particle of each sector lies off the moment-fitted ellipse (2D) or ellipsoid (3D),
    measured along the radius in units of d0. A smooth surface on a lattice gives about 0.3."""
    dim = position.shape[1]
    centre = (mass[:, None] * position).sum(axis=0) / mass.sum()
    axes = drop_semi_axes(position, mass)
    x = position - centre
    rho = np.sqrt(((x / axes) ** 2).sum(axis=1))  # 1 on the fitted surface
    radius = np.linalg.norm(x, axis=1)
    if dim == 2:
        sector = np.floor((np.arctan2(x[:, 1], x[:, 0]) + np.pi) / (2 * np.pi) * sectors).astype(int) % sectors
    else:
        n_theta = max(2, sectors // 6)
        cos_t = np.clip(x[:, 2] / np.maximum(radius, 1e-300), -1, 1)
        it = np.minimum(((cos_t + 1) / 2 * n_theta).astype(int), n_theta - 1)
        ip = np.floor((np.arctan2(x[:, 1], x[:, 0]) + np.pi) / (2 * np.pi) * (sectors // n_theta * 2)).astype(int)
        sector = it * (sectors // n_theta * 2) + ip
    off = []
    for s in np.unique(sector):
        k = np.where(sector == s)[0]
        j = k[np.argmax(rho[k])]
        # distance off the surface along the radius: (rho - 1) * radius / rho
        off.append((rho[j] - 1) * radius[j] / rho[j] / spacing)
    off = np.asarray(off)
    return float(np.sqrt(((off - off.mean()) ** 2).mean()))


def bessel_j(order: int, x, samples: int = 256):
    """Bessel function J_order(x) of integer order, by Bessel's integral
    J_n(x) = (1/pi) int_0^pi cos(n s - x sin s) ds; the midpoint rule on this periodic integrand
    converges geometrically, to round-off for |x| below about samples / 2."""
    x = np.asarray(x, dtype=float)
    s = (np.arange(samples) + 0.5) * np.pi / samples
    return np.cos(order * s - x[..., None] * np.sin(s)).mean(axis=-1)


def bessel_j1_zeros(count: int):
    """The first `count` positive zeros of J_1 (3.8317, 7.0156, ...), by Newton's method from
    McMahon's asymptotic guesses; J_1' = J_0 - J_1 / x."""
    k = np.arange(1, count + 1) + 0.25
    x = k * np.pi - 3.0 / (8.0 * k * np.pi)
    for _ in range(8):
        j1 = bessel_j(1, x)
        x = x - j1 / (bessel_j(0, x) - j1 / x)
    return x


def spin_down_velocity(r, t, omega, radius, nu, terms: int = 60):
    """Azimuthal velocity of the spin-down of rigid rotation u = omega r in a circular container of
    `radius` whose wall stops at t = 0 (the axisymmetric solution of the Navier-Stokes equations, any Re):
        u(r, t) = sum_n A_n J_1(j_n r / R) exp(-j_n^2 nu t / R^2),   A_n = -2 omega R / (j_n J_0(j_n)),
    j_n the zeros of J_1 (expanding omega r in J_1(j_n r / R): int_0^1 s^2 J_1(j s) ds = J_2(j) / j and
    J_2(j_n) = -J_0(j_n)). The slowest mode decays at j_1^2 nu / R^2 = 14.68 nu / R^2."""
    r = np.asarray(r, dtype=float)
    zeros = bessel_j1_zeros(terms)
    amplitude = -2.0 * omega * radius / (zeros * bessel_j(0, zeros))
    decay = np.exp(-zeros**2 * nu * t / radius**2)
    return (amplitude * decay * bessel_j(1, np.clip(r / radius, 0.0, 1.0)[..., None] * zeros)).sum(axis=-1)


def square_array_drag(solid_fraction):
    """Dimensionless Stokes drag K = F / (mu U) per unit length of a cylinder in a square array, U the
    mean (Darcy, superficial) velocity (Sangani & Acrivos 1982, their series to phi^3)."""
    phi = solid_fraction
    return 4.0 * np.pi / (-0.5 * np.log(phi) - 0.738 + phi - 0.887 * phi**2 + 2.038 * phi**3)


def cylinder_array_darcy_velocity(body_force, nu, period, radius):
    """Mean velocity over a periodic cell of side `period` holding a cylinder of `radius`, driven by a
    body force per unit mass on the fluid: the drag per cylinder, F L^2 rho (a mean pressure gradient
    rho F acting over the whole cell, as Sangani & Acrivos define it), equals mu K U."""
    phi = np.pi * radius**2 / period**2
    return body_force * period**2 / (nu * square_array_drag(phi))
