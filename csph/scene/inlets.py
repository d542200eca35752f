"""Inlet geometry (paper 3.5.2): the exit plane's particle pattern, the reservoir behind it, and the
hole an inlet cuts in the walls it sits in.

An inlet's exit plane is spanned by in-plane axes u (and v in 3D) normal to the inflow direction n.
Its pattern is a set of in-plane offsets, each with the area it stands for: concentric rings for a
circle (csph.scene.curved.annulus_rings), a lattice of equal cells for a rectangle or a 2D slot, so
that the areas add up to the exit area exactly. A reservoir layer is the pattern at a signed distance
s = (x - centre) . n behind the exit (s < 0); layer k starts at s = -(k + 1/2) d0. Each particle of a
layer carries rho0 * area * d0, so one layer that crosses the exit brings A d0 of fluid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from csph.case.derived import inlet_area, speed_factor  # noqa: F401  (speed_factor re-exported)
from csph.case.schema import Case, Inlet
from csph.scene.curved import annulus_rings, axis_frame


@dataclass
class InletGeometry:
    centre: np.ndarray  # (dim,) [m]
    normal: np.ndarray  # (dim,) unit inflow direction
    offsets: np.ndarray  # (m, dim) in-plane offsets of one layer from the centre [m]
    areas: np.ndarray  # (m,) the exit area each particle of a layer stands for [m^2; 2D: m]
    half_widths: tuple  # the footprint: (radius,) for a circle, (a/2, b/2) for a rectangle, (w/2,) for a slot
    axes: tuple  # in-plane unit axes (u,) in 2D, (u, v) in 3D
    layers: int
    area: float  # the exit area A

    def layer(self, s: float) -> np.ndarray:
        """Positions of one layer at signed distance s from the exit plane."""
        return self.centre + s * self.normal + self.offsets

    def in_footprint(self, points: np.ndarray, margin: float) -> np.ndarray:
        """Points whose projection on the exit plane lies within the opening widened by `margin`."""
        rel = points - self.centre
        if len(self.axes) == 1:
            return np.abs(rel @ self.axes[0]) <= self.half_widths[0] + margin
        a = rel @ self.axes[0]
        b = rel @ self.axes[1]
        if len(self.half_widths) == 1:
            return a * a + b * b <= (self.half_widths[0] + margin) ** 2
        return (np.abs(a) <= self.half_widths[0] + margin) & (np.abs(b) <= self.half_widths[1] + margin)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        return (points - self.centre) @ self.normal


def inlet_layers(case: Case, inlet: Inlet) -> int:
    if inlet.layers != "auto":
        return int(inlet.layers)
    return math.ceil(2.0 * case.particles.smoothing_ratio - 1e-9) + 1


def _cells(width: float, d0: float) -> np.ndarray:
    n = max(1, int(round(width / d0)))
    return (np.arange(n) + 0.5) * width / n - 0.5 * width


def inlet_geometry(case: Case, inlet: Inlet) -> InletGeometry:
    dim = case.dimension
    d0 = case.particles.spacing
    n = np.asarray(inlet.direction, dtype=float)
    n /= np.linalg.norm(n)
    centre = np.asarray(inlet.centre, dtype=float)
    if dim == 2:
        u = np.array([-n[1], n[0]])
        t = _cells(inlet.diameter, d0)
        offsets = t[:, None] * u
        areas = np.full(len(t), inlet.diameter / len(t))
        return InletGeometry(centre, n, offsets, areas, (0.5 * inlet.diameter,), (u,), inlet_layers(case, inlet),
                             inlet_area(inlet, dim))
    if inlet.shape == "circle":
        _, u, v = axis_frame(n)
        r, theta, areas = annulus_rings(0.5 * inlet.diameter, 0.0, d0, d0)
        offsets = (r * np.cos(theta))[:, None] * u + (r * np.sin(theta))[:, None] * v
        half = (0.5 * inlet.diameter,)
    else:
        if inlet.orientation is not None:
            u = np.asarray(inlet.orientation, dtype=float)
            u = u - (u @ n) * n
        else:
            u = np.eye(3)[int(np.argmin(np.abs(n)))]
            u = u - (u @ n) * n
        u /= np.linalg.norm(u)
        v = np.cross(n, u)
        a, b = inlet.size
        ta, tb = _cells(a, d0), _cells(b, d0)
        offsets = (ta[:, None, None] * u + tb[None, :, None] * v).reshape(-1, 3)
        areas = np.full(len(offsets), a * b / len(offsets))
        half = (0.5 * a, 0.5 * b)
        u, v = u, v
    return InletGeometry(centre, n, offsets, areas, half, (u, v), inlet_layers(case, inlet), inlet_area(inlet, dim))


def base_speed(inlet: Inlet, dim: int) -> float:
    return inlet.velocity if inlet.velocity is not None else inlet.flow_rate / inlet_area(inlet, dim)


def reservoir_particles(case: Case, geometries: list[InletGeometry]):
    """(position, velocity, mass, inlet index) of every inlet's initial reservoir."""
    dim = case.dimension
    d0 = case.particles.spacing
    rho0 = case.fluid.density
    pos, vel, mass, which = [], [], [], []
    for k, (inlet, g) in enumerate(zip(case.inlets, geometries)):
        speed = base_speed(inlet, dim) * speed_factor(inlet, 0.0)
        for layer in range(g.layers):
            p = g.layer(-(layer + 0.5) * d0)
            pos.append(p)
            vel.append(np.tile(speed * g.normal, (len(p), 1)))
            mass.append(rho0 * g.areas * d0)
            which.append(np.full(len(p), k, dtype=np.int16))
    if not pos:
        return np.zeros((0, dim)), np.zeros((0, dim)), np.zeros(0), np.zeros(0, dtype=np.int16)
    return np.concatenate(pos), np.concatenate(vel), np.concatenate(mass), np.concatenate(which)


def cut_wall_holes(wall_pos: np.ndarray, geometries: list[InletGeometry], d0: float, wall_thickness: float):
    """Mask of the wall particles to keep: those in an inlet's opening (its footprint widened by just under
    d0/2) between the exit plane and the back of its reservoir are removed, so the reservoir feeds through
    the wall it sits in. A wall particle d0/2 outside the footprint stands d0 from the reservoir's outer
    particles (half a spacing inside it) and stays: removing it too would open a gap of 2 d0 beside the
    reservoir, through which a filled mould leaks."""
    keep = np.ones(len(wall_pos), dtype=bool)
    for g in geometries:
        s = g.signed_distance(wall_pos)
        behind = (s <= 0.5 * d0) & (s >= -(g.layers + 1) * d0 - wall_thickness)
        keep &= ~(behind & g.in_footprint(wall_pos, 0.49 * d0))
    return keep
