"""Slow, obviously-correct all-pairs numpy references of every pair loop in csph.sph.passes."""

from __future__ import annotations

import numpy as np

FLUID, WALL = 0, 1


def wendland(r, h, dim):
    w0 = 7 / (64 * np.pi * h**2) if dim == 2 else 21 / (256 * np.pi * h**3)
    q = r / h
    return np.where(q < 2, w0 * (2 - q) ** 4 * (2 * q + 1), 0.0)


def wendland_dwdr(r, h, dim):
    w0 = 7 / (64 * np.pi * h**2) if dim == 2 else 21 / (256 * np.pi * h**3)
    q = r / h
    return np.where(q < 2, -10 * q * w0 / h * (2 - q) ** 3, 0.0)


def pairs(position, box_length, periodic):
    """x_ij (n, n, dim) with minimum image, r_ij (n, n)."""
    x = position[:, None, :] - position[None, :, :]
    for d in range(position.shape[1]):
        if periodic[d]:
            L = box_length[d]
            x[..., d] -= L * np.round(x[..., d] / L)
    r = np.linalg.norm(x, axis=-1)
    return x, r


def grad_w(x, r, h, dim):
    """grad_i W_ij = x_ij / r dW/dr, zero on the diagonal."""
    with np.errstate(invalid="ignore", divide="ignore"):
        g = x * (wendland_dwdr(r, h, dim) / r)[..., None]
    g[r == 0] = 0.0
    return g


def wall_extrapolation(position, velocity, pressure, density, kind, h, box_length, periodic, rest_pressure,
                       gravity, hydrostatic):
    x, r = pairs(position, box_length, periodic)
    w = np.where((r < 2 * h) & (kind[None, :] == FLUID), 2 * h - r, 0.0)
    np.fill_diagonal(w, 0.0)
    p = pressure.copy()
    # the velocity the viscous terms see: a fluid particle's own, a wall particle's ghost velocity
    ghost = np.where((kind == FLUID)[:, None], velocity, 0.0)
    pj = pressure[None, :] + (density[None, :] * (x @ gravity) if hydrostatic else np.zeros_like(r))
    for i in np.where(kind == WALL)[0]:
        s = w[i].sum()
        if s > 0:
            p[i] = (pj[i] * w[i]).sum() / s
            ghost[i] = -(w[i][:, None] * velocity).sum(axis=0) / s
        else:
            p[i] = rest_pressure
    return p, ghost


def density_gradient(position, density, mass, kind, h, box_length, periodic):
    dim = position.shape[1]
    x, r = pairs(position, box_length, periodic)
    g = grad_w(x, r, h, dim)
    vol = mass / density
    out = np.zeros_like(position)
    for i in np.where(kind == FLUID)[0]:
        sel = (kind == FLUID) & (r[i] < 2 * h)
        sel[i] = False
        M = np.einsum("j,ja,jb->ab", vol[sel], -x[i, sel], g[i, sel])
        b = np.einsum("j,j,jb->b", vol[sel], density[sel] - density[i], g[i, sel])
        if np.prod(np.diag(M)) > 0 and np.linalg.det(M) > 1e-3 * np.prod(np.diag(M)):
            out[i] = np.linalg.solve(M, b)
    return out


def corrected_gradients(position, h, box_length, periodic, correction, corrected):
    """S_ij: grad_i W_ij, or A_i^{-1} x_ji W_ij where corrected[i] (paper eq. 28)."""
    dim = position.shape[1]
    x, r = pairs(position, box_length, periodic)
    g = grad_w(x, r, h, dim)
    if correction is not None:
        w = wendland(r, h, dim)
        for i in np.where(corrected)[0]:
            g[i] = np.einsum("ab,jb->ja", correction[i], -x[i]) * w[i][:, None]
            g[i, i] = 0.0
    return g


def velocity_gradient_and_density_rate(position, velocity, ghost, density, mass, kind, h, box_length, periodic,
                                       diffusion_form, zeta, c, density_grad, correction=None, corrected=None):
    dim = position.shape[1]
    x, r = pairs(position, box_length, periodic)
    g_plain = grad_w(x, r, h, dim)
    g = corrected_gradients(position, h, box_length, periodic, correction, corrected)
    vol = mass / density
    u_visc = np.where((kind == WALL)[:, None], ghost, velocity)
    L = np.zeros((len(kind), dim, dim))
    drho = np.zeros(len(kind))
    for i in range(len(kind)):
        if kind[i] not in (FLUID, WALL):
            continue
        sel = np.isin(kind, (FLUID, WALL)) & (r[i] < 2 * h)
        sel[i] = False
        L[i] = np.einsum("j,ja,jb->ab", vol[sel], u_visc[sel] - u_visc[i], g[i, sel])
        if kind[i] == FLUID:
            drho[i] = density[i] * np.einsum("j,ja,ja->", vol[sel], velocity[i] - velocity[sel], g[i, sel])
            fs = sel & (kind == FLUID)
            if diffusion_form:
                diff = density[fs] - density[i]
                x_ji = -x[i, fs]
                if diffusion_form == 2:
                    diff = diff - 0.5 * np.einsum("ja,ja->j", density_grad[i] + density_grad[fs], x_ji)
                psi = 2 * diff[:, None] * x_ji / (r[i, fs] ** 2)[:, None]
                drho[i] += zeta * h * c * np.einsum("j,ja,ja->", vol[fs], psi, g_plain[i, fs])
    return L.reshape(len(kind), dim * dim), drho


def momentum_rate(position, velocity, ghost, density, pressure, stress_full, mass, kind, h, box_length, periodic,
                  c, chi, alpha, beta, eta_laplacian, body_force, correction=None, corrected=None):
    """stress_full: (n, dim, dim) extra stress tensors."""
    dim = position.shape[1]
    x, r = pairs(position, box_length, periodic)
    g = grad_w(x, r, h, dim)
    s_grad = corrected_gradients(position, h, box_length, periodic, correction, corrected)
    acc = np.zeros_like(position)
    eye = np.eye(dim)
    sigma = -pressure[:, None, None] * eye + stress_full
    u_visc = np.where((kind == WALL)[:, None], ghost, velocity)
    for i in np.where(kind == FLUID)[0]:
        sel = np.isin(kind, (FLUID, WALL)) & (r[i] < 2 * h)
        sel[i] = False
        s_term = sigma[i] / density[i] ** 2 + sigma[sel] / (density[sel] ** 2)[:, None, None]
        a = np.einsum("j,jab,jb->a", mass[sel], s_term, s_grad[i, sel])
        if eta_laplacian > 0:
            xdotg = np.einsum("ja,ja->j", x[i, sel], g[i, sel])
            coef = 2 * eta_laplacian * mass[sel] * xdotg / (density[i] * density[sel] * r[i, sel] ** 2)
            a += (coef[:, None] * (velocity[i] - u_visc[sel])).sum(axis=0)
        vdotx = np.einsum("ja,ja->j", velocity[i] - velocity[sel], x[i, sel])
        mu = h * vdotx / (r[i, sel] ** 2 + 0.01 * h * h)
        pi = np.where(vdotx < 0, (-alpha * c * mu + beta * mu**2) / (0.5 * (density[i] + density[sel])), 0.0)
        a -= chi * np.einsum("j,j,ja->a", mass[sel], pi, g[i, sel])
        acc[i] = a + body_force
    return acc


def shifting_displacement(position, density, mass, kind, h, spacing, box_length, periodic, diffusivity,
                          anticlumping, max_shift, detect_surface=True):
    """Fickian shift -D sum_j V_j (1 + R (W_ij / W(d0))^4) grad_i W_ij for fluid particles with a full
    kernel support (position divergence >= dim - 0.5; all of them without `detect_surface`), capped at
    max_shift."""
    dim = position.shape[1]
    x, r = pairs(position, box_length, periodic)
    g = grad_w(x, r, h, dim)
    w = wendland(r, h, dim) / wendland(np.array(spacing), h, dim)
    vol = mass / density
    shift = np.zeros_like(position)
    for i in np.where(kind == FLUID)[0]:
        sel = np.isin(kind, (FLUID, WALL)) & (r[i] < 2 * h)
        sel[i] = False
        grad_c = np.einsum("j,j,ja->a", vol[sel], 1 + anticlumping * w[i, sel] ** 4, g[i, sel])
        divergence = -np.einsum("j,ja,ja->", vol[sel], x[i, sel], g[i, sel])
        if detect_surface and divergence < dim - 0.5:
            continue
        s = -diffusivity * grad_c
        length = np.linalg.norm(s)
        shift[i] = s if length <= max_shift else s * max_shift / length
    return shift


def correction_matrices(position, density, mass, kind, h, box_length, periodic):
    """A_i^{-1} with A_i = sum_j V_j x_ji x_ji^T W_ij over fluid and wall neighbours, the kernel sums
    sum_j V_j W_ij (the particle itself included) and whether a wall particle is within the support."""
    dim = position.shape[1]
    x, r = pairs(position, box_length, periodic)
    w = wendland(r, h, dim)
    vol = mass / density
    n = len(kind)
    inv = np.zeros((n, dim, dim))
    shepard = np.zeros(n)
    wall_near = np.zeros(n, bool)
    for i in np.where(kind == FLUID)[0]:
        sel = np.isin(kind, (FLUID, WALL)) & (r[i] < 2 * h)
        shepard[i] = (vol[sel] * w[i, sel]).sum()  # includes j = i
        sel[i] = False
        wall_near[i] = np.any(sel & (kind == WALL))
        x_ji = -x[i, sel]
        A = np.einsum("j,ja,jb->ab", vol[sel] * w[i, sel], x_ji, x_ji)
        inv[i] = np.linalg.inv(A)
    return inv, shepard, wall_near
