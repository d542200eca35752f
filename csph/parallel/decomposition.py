"""Recursive coordinate bisection: one box per rank, computed in numpy, identical on every rank.

The boxes tile space: on open axes the outermost faces lie at -inf and +inf, so every point has exactly
one owner, also a particle that has drifted out of the simulation region (the guard then names it).
Periodic axes are cut only inside [lower, upper), where the integrator keeps positions.
"""

from __future__ import annotations

import numpy as np


class Decomposition:
    """Per rank r the box [lower[r], upper[r]) (half open on every axis), and the bisection tree that cut
    them: `cuts` rows (axis, position, left node, right node), a node below 0 being the leaf of rank
    -node - 1. Without a tree (boxes given directly) points are matched against every box."""

    def __init__(self, lower: np.ndarray, upper: np.ndarray, cuts: np.ndarray | None = None):
        self.lower = np.asarray(lower, dtype=np.float64)
        self.upper = np.asarray(upper, dtype=np.float64)
        self.cuts = cuts

    @property
    def size(self) -> int:
        return self.lower.shape[0]

    def owner(self, position: np.ndarray) -> np.ndarray:
        """The rank whose box holds each point: down the bisection tree, O(N log P)."""
        if self.cuts is None or len(self.cuts) == 0:
            out = np.full(len(position), -1, dtype=np.int64)
            for r in range(self.size):
                inside = np.all((position >= self.lower[r]) & (position < self.upper[r]), axis=1)
                out[inside] = r
            out[out < 0] = 0  # a non-finite position: rank 0, where the guard stops the run
            return out
        node = np.zeros(len(position), dtype=np.int64)
        active = node >= 0
        while active.any():
            rows = np.flatnonzero(active)
            cut = self.cuts[node[rows]]
            axis = cut[:, 0].astype(np.int64)
            x = position[rows, axis]
            # NaN compares false: a non-finite point goes right, to some leaf, where the guard stops it
            node[rows] = np.where(x < cut[:, 1], cut[:, 2], cut[:, 3]).astype(np.int64)
            active = node >= 0
        return -node - 1

    def neighbours_of(self, r: int, radius: float, period: np.ndarray) -> list[int]:
        """The ranks whose boxes come within `radius` of box r (periodic images included)."""
        out = []
        for q in range(self.size):
            if q == r:
                continue
            gap2 = 0.0
            for d in range(self.lower.shape[1]):
                lo, hi = self.lower[q, d], self.upper[q, d]
                a, b = self.lower[r, d], self.upper[r, d]
                gap = max(lo - b, a - hi, 0.0)
                if period[d] > 0:
                    for shift in (-period[d], period[d]):
                        gap = min(gap, max(lo + shift - b, a - (hi + shift), 0.0))
                gap2 += gap * gap
            if gap2 < radius * radius:
                out.append(q)
        return out

    def distance_to_box(self, position: np.ndarray, r: int, period: np.ndarray) -> np.ndarray:
        """Distance from each point to box r, through the periodic images where an axis is periodic."""
        total = np.zeros(len(position))
        for d in range(position.shape[1]):
            x = position[:, d]
            lo, hi = self.lower[r, d], self.upper[r, d]
            gap = np.maximum(np.maximum(lo - x, x - hi), 0.0)
            if period[d] > 0:
                for shift in (-period[d], period[d]):
                    gap = np.minimum(gap, np.maximum(np.maximum(lo - (x + shift), (x + shift) - hi), 0.0))
            total += gap * gap
        return np.sqrt(total)


def bisect(points: np.ndarray, weights: np.ndarray, ranks: int, region_lower, region_upper,
           periodic) -> Decomposition:
    """Boxes for `ranks` ranks, cutting the weighted points in proportion to the ranks on either side.

    Each cut is normal to the longest side of the points' extent in the box being cut; the cut sits at
    the weighted quantile, so each rank gets its share of the weight (the particle count, or a measured
    cost). A box with no points is cut at its middle, so that every rank still gets a box.
    """
    dim = points.shape[1]
    region_lower = np.asarray(region_lower, dtype=np.float64)
    region_upper = np.asarray(region_upper, dtype=np.float64)
    periodic = np.asarray(periodic, dtype=bool)
    lower = np.where(periodic, region_lower, -np.inf)
    upper = np.where(periodic, region_upper, np.inf)
    out_lower = np.empty((ranks, dim))
    out_upper = np.empty((ranks, dim))
    cuts: list[list[float]] = []

    def split(rows, first, count, lo, hi, extent_lo, extent_hi) -> int:
        """Cut for ranks first .. first + count - 1; returns the tree node (a leaf: -rank - 1)."""
        if count == 1:
            out_lower[first], out_upper[first] = lo, hi
            return -first - 1
        left = count // 2
        if len(rows):
            p = points[rows]
            span = p.max(axis=0) - p.min(axis=0)
            axis = int(np.argmax(span))
            order = np.argsort(p[:, axis], kind="stable")
            cumulative = np.cumsum(weights[rows][order])
            target = cumulative[-1] * left / count
            k = int(np.searchsorted(cumulative, target))
            k = min(max(k, 0), len(order) - 1)
            sorted_x = p[order, axis]
            # cut between two distinct coordinates, so that no point sits on the cut
            below = sorted_x[k]
            above_candidates = sorted_x[sorted_x > below]
            cut = 0.5 * (below + above_candidates[0]) if len(above_candidates) else below + 1e-9 * max(abs(below), 1.0)
        else:
            span = extent_hi - extent_lo
            axis = int(np.argmax(span))
            cut = 0.5 * (extent_lo[axis] + extent_hi[axis])
        mask = points[rows, axis] < cut if len(rows) else np.zeros(0, dtype=bool)
        hi_left = hi.copy()
        hi_left[axis] = cut
        lo_right = lo.copy()
        lo_right[axis] = cut
        ext_hi_left = extent_hi.copy()
        ext_hi_left[axis] = cut
        ext_lo_right = extent_lo.copy()
        ext_lo_right[axis] = cut
        node = len(cuts)
        cuts.append([float(axis), float(cut), 0.0, 0.0])
        cuts[node][2] = split(rows[mask], first, left, lo, hi_left, extent_lo, ext_hi_left)
        cuts[node][3] = split(rows[~mask], first + left, count - left, lo_right, hi, ext_lo_right, extent_hi)
        return node

    finite = np.all(np.isfinite(points), axis=1)
    rows = np.flatnonzero(finite)
    split(rows, 0, ranks, lower, upper, region_lower.copy(), region_upper.copy())
    return Decomposition(out_lower, out_upper, np.array(cuts, dtype=np.float64).reshape(-1, 4))
