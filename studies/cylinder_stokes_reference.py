"""An independent reference for the eddy between the cylinders of cases/cylinder_channel_oldroyd_b.yaml:
the Newtonian flow of that geometry on a staggered finite-difference grid, not SPH.

The geometry is the case's (Lr = 2.5): a periodic cell 0.05 m long, a channel 0.08 m high with no-slip
walls, a cylinder of radius 0.02 m on the centreline. The flow is driven by a uniform body force, as in the
case. On a MAC grid (u on vertical faces, v on horizontal faces, p at cell centres) the script solves

    rho (u . grad) u - mu lap(u) + grad p + (mu / K) chi u = rho F,    div u = 0,

with the cylinder imposed by Brinkman penalisation: chi is the solid fraction of each velocity face (from
sub-samples), K a permeability small enough that the velocity inside the cylinder is below 1e-8 of the
mean. The inertia term is taken by Picard iteration (Oseen form); at the forces of the case (Re = U r_c /
nu below 0.3) it changes the eddy by little, and `--force 0` gives the Stokes limit, where the measures
do not depend on the force at all.

From u it builds the stream function of the upper half channel, psi = integral of u dy from the centreline,
and prints the same measures as studies/cylinder_vortex.py: the eddy's strength -min(psi) / Q over the
fluid between the two cylinder centres, the share of that fluid inside the eddy, and, on the line midway
between the cylinders, the centreline velocity and the largest backflow over the mean velocity.

Run at three grids to see the convergence (the penalised wall is first order in the grid spacing):

    python studies/cylinder_stokes_reference.py --cells 40,80,160 [--force 5e-4]

--cells is the number of cells across the 10 mm gap between neighbouring cylinders.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

LC, H, RC = 0.05, 0.08, 0.02  # cell length, channel height, cylinder radius [m]
XC, YC = LC / 2, H / 2  # cylinder centre [m]
RHO, NU = 1000.0, 1.0e-4  # the case's density [kg/m^3] and kinematic viscosity [m^2/s]


def solid_fraction(x, y, dx, dy, radius=RC, sub=6):
    """Share of the rectangle dx x dy centred on each (x, y) that lies inside the cylinder."""
    offsets = (np.arange(sub) + 0.5) / sub - 0.5
    inside = np.zeros(np.broadcast(x, y).shape)
    for ox in offsets:
        for oy in offsets:
            inside += (x + ox * dx - XC) ** 2 + (y + oy * dy - YC) ** 2 < radius**2
    return inside / sub**2


def next_in_x(a):
    """The neighbour at i + 1 of each entry (periodic in x, the first axis)."""
    return np.roll(a, -1, axis=0)


def previous_in_x(a):
    """The neighbour at i - 1 of each entry (periodic in x)."""
    return np.roll(a, 1, axis=0)


class Grid:
    """Index maps of the staggered unknowns: u (nx x ny, periodic in x), v (nx x (ny - 1) interior faces),
    p (nx x ny)."""

    def __init__(self, cells_across_gap: int, radius: float = RC):
        self.radius = radius  # 0: the empty channel, whose flow is plane Poiseuille's (the solver's check)
        self.dx = self.dy = (LC - 2 * RC) / cells_across_gap
        self.nx = int(round(LC / self.dx))
        self.ny = int(round(H / self.dy))
        nx, ny = self.nx, self.ny
        self.u = np.arange(nx * ny).reshape(nx, ny)
        self.v = nx * ny + np.arange(nx * (ny - 1)).reshape(nx, ny - 1)  # faces j = 1 .. ny - 1
        self.p = nx * ny + nx * (ny - 1) + np.arange(nx * ny).reshape(nx, ny)
        self.size = int(self.p.max()) + 1
        i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
        self.xu, self.yu = i * self.dx, (j + 0.5) * self.dy
        iv, jv = np.meshgrid(np.arange(nx), np.arange(1, ny), indexing="ij")
        self.xv, self.yv = (iv + 0.5) * self.dx, jv * self.dy


def assemble(g: Grid, mu: float, permeability: float, advecting_u=None, advecting_v=None):
    dx, dy = g.dx, g.dy
    rows, cols, vals = [], [], []

    def add(r, c, v):
        r, c = np.broadcast_arrays(r, c)
        rows.append(r.ravel())
        cols.append(c.ravel())
        vals.append(np.broadcast_to(v, r.shape).ravel().astype(float))

    ip, im = next_in_x, previous_in_x
    # --- x momentum on u faces
    chi_u = solid_fraction(g.xu, g.yu, dx, dy, g.radius)
    u = g.u
    diag = mu * (2 / dx**2 + 2 / dy**2) + mu / permeability * chi_u
    # the no-slip walls: the ghost u below y = 0 (above y = H) is minus the first (last) row
    diag[:, 0] += mu / dy**2
    diag[:, -1] += mu / dy**2
    add(u, u, diag)
    add(u, ip(u), -mu / dx**2)
    add(u, im(u), -mu / dx**2)
    add(u[:, 1:], u[:, :-1], -mu / dy**2)
    add(u[:, :-1], u[:, 1:], -mu / dy**2)
    add(u, g.p, 1 / dx)  # (p_i - p_{i-1}) / dx: u face i lies between cells i - 1 and i
    add(u, im(g.p), -1 / dx)
    # --- y momentum on interior v faces
    chi_v = solid_fraction(g.xv, g.yv, dx, dy, g.radius)
    v = g.v
    add(v, v, mu * (2 / dx**2 + 2 / dy**2) + mu / permeability * chi_v)
    add(v, ip(v), -mu / dx**2)
    add(v, im(v), -mu / dx**2)
    add(v[:, 1:], v[:, :-1], -mu / dy**2)  # v = 0 on the walls: no term at j = 0 and j = ny
    add(v[:, :-1], v[:, 1:], -mu / dy**2)
    add(v, g.p[:, 1:], 1 / dy)
    add(v, g.p[:, :-1], -1 / dy)
    # --- inertia, Oseen form with the previous iterate's velocity (first-order upwind)
    if advecting_u is not None:  # on u faces: u itself and v averaged to the face; on v faces the reverse
        for field, (au, av) in ((u, (advecting_u["u"], advecting_u["v"])),
                                (v, (advecting_v["u"], advecting_v["v"]))):
            pos, neg = np.maximum(au, 0) / dx, np.minimum(au, 0) / dx
            add(field, field, RHO * (pos - neg))
            add(field, im(field), -RHO * pos)
            add(field, ip(field), RHO * neg)
            pos, neg = np.maximum(av, 0) / dy, np.minimum(av, 0) / dy
            add(field, field, RHO * (pos - neg))
            add(field[:, 1:], field[:, :-1], -RHO * pos[:, 1:])
            add(field[:, :-1], field[:, 1:], RHO * neg[:, :-1])
    # --- continuity in each cell; the last cell's row pins the pressure instead (the rows sum to zero)
    pc = g.p
    add(pc, ip(u), 1 / dx)
    add(pc, u, -1 / dx)
    add(pc[:, :-1], v, 1 / dy)  # the face above cell j is v face j + 1, stored at column j
    add(pc[:, 1:], v, -1 / dy)
    rows, cols, vals = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
    pin = int(g.p[-1, -1])
    other = rows != pin
    rows, cols, vals = np.r_[rows[other], pin], np.r_[cols[other], pin], np.r_[vals[other], 1.0]
    return sp.csr_matrix((vals, (rows, cols)), shape=(g.size, g.size))


def advecting_velocities(g: Grid, x):
    u = x[g.u]
    v = np.zeros((g.nx, g.ny + 1))
    v[:, 1:-1] = x[g.v]
    ip, im = next_in_x, previous_in_x
    # v at u faces: average of the four v faces around it
    v_at_u = 0.25 * (v[:, :-1] + v[:, 1:] + im(v[:, :-1]) + im(v[:, 1:]))
    # u at v faces (interior): average of the four u faces around it
    u_at_v = 0.25 * (u[:, :-1] + u[:, 1:] + ip(u[:, :-1]) + ip(u[:, 1:]))
    return {"u": u, "v": v_at_u}, {"u": u_at_v, "v": v[:, 1:-1]}


def solve(cells: int, force: float, picard: int = 30, radius: float = RC):
    g = Grid(cells, radius)
    mu = RHO * NU
    permeability = 1e-6 * g.dx**2
    b = np.zeros(g.size)
    rhs_force = RHO * (force if force > 0 else 1.0)
    b[g.u.ravel()] = rhs_force * (1 - solid_fraction(g.xu, g.yu, g.dx, g.dy, g.radius)).ravel()
    x = spla.spsolve(assemble(g, mu, permeability), b)
    iterations, change = 0, 0.0
    if force > 0:
        for iterations in range(1, picard + 1):
            adv_u, adv_v = advecting_velocities(g, x)
            x_new = spla.spsolve(assemble(g, mu, permeability, adv_u, adv_v), b)
            change = np.max(np.abs(x_new - x)) / np.max(np.abs(x_new))
            x = x_new
            if change < 1e-8:
                break
    return g, x, iterations, change


def measures(g: Grid, x):
    u = x[g.u]  # (nx, ny), u faces at x = i dx, y = (j + 1/2) dy
    ny_half = g.ny // 2
    upper = u[:, ny_half:]  # the upper half channel, cells from the centreline up
    psi = np.concatenate([np.zeros((g.nx, 1)), np.cumsum(upper * g.dy, axis=1)], axis=1)  # at y_j faces
    q = float(np.median(psi[:, -1]))
    y_nodes = YC + np.arange(psi.shape[1]) * g.dy
    x_faces = g.dx * np.arange(g.nx)
    # the periodic cell runs from one cylinder centre's midway line to the next, so all of its fluid lies
    # between two neighbouring centres
    between = ((x_faces[:, None] - XC) ** 2 + (y_nodes[None, :] - YC) ** 2) > RC**2
    eddy = between & (psi < -1e-4 * q)  # the threshold of studies/cylinder_vortex.py
    midway = u[0, ny_half:]
    mean = q / (H / 2)
    inside = solid_fraction(g.xu, g.yu, g.dx, g.dy) > 0.999
    return {
        "flow_rate": q,
        "eddy_strength": float(max(0.0, -psi[between].min()) / q),
        "eddy_area_share": float(np.count_nonzero(eddy) / np.count_nonzero(between)),
        "midway_backflow": float(max(0.0, -midway.min()) / mean),
        "midway_centreline_u": float(midway[0] / mean),
        "leak_inside_cylinder": float(np.abs(u[inside]).max() / mean),
    }


def channel_check(cells: int = 20) -> float:
    """The solver on the channel without its cylinder: the relative error of its flow rate against plane
    Poiseuille's, F H^3 / (12 nu) for the whole channel (second order in the grid spacing)."""
    g, x, _, _ = solve(cells, 0.0, radius=0.0)
    flow_rate = float(np.median(np.sum(x[g.u] * g.dy, axis=1)))
    return flow_rate / (H**3 / (12 * NU)) - 1.0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", default="40,80,160", help="grid cells across the 10 mm gap, comma-separated")
    ap.add_argument("--force", type=float, default=0.0,
                    help="body force [m/s^2]; 0 (default) is the Stokes limit")
    ap.add_argument("--json")
    ap.add_argument("--check", action="store_true",
                    help="first solve the channel without the cylinder and print its error against Poiseuille")
    args = ap.parse_args()
    if args.check:
        print(json.dumps({"poiseuille_flow_rate_error": channel_check()}), flush=True)
    results = []
    for cells in (int(c) for c in args.cells.split(",")):
        t0 = time.perf_counter()
        g, x, iterations, change = solve(cells, args.force)
        r = measures(g, x)
        r.update(cells_across_gap=cells, grid=[g.nx, g.ny], force=args.force, picard_iterations=iterations,
                 picard_last_change=change,
                 reynolds=(r["flow_rate"] / (H / 2)) * RC / NU if args.force > 0 else 0.0,
                 seconds=round(time.perf_counter() - t0, 1))
        results.append(r)
        print(json.dumps(r), flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
