"""The compiled loops of the STL column grid (csph.scene.stl.column_grid, Surface.inside), in a module of
their own so that reading and checking a case imports no numba unless it builds or queries a mould."""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def _bin_columns(first, last, nx, ny, entries):
    count = np.zeros(nx * ny + 1, dtype=np.int64)
    for t in range(len(first)):
        for i in range(first[t, 0], last[t, 0] + 1):
            for j in range(first[t, 1], last[t, 1] + 1):
                count[i * ny + j + 1] += 1
    start = np.cumsum(count)
    fill = start[:-1].copy()
    triangles = np.empty(entries, dtype=np.int64)
    for t in range(len(first)):
        for i in range(first[t, 0], last[t, 0] + 1):
            for j in range(first[t, 1], last[t, 1] + 1):
                triangles[fill[i * ny + j]] = t
                fill[i * ny + j] += 1
    return start, triangles


@nb.njit(cache=True, inline="always")
def _side(vertices, u, v, px, py):
    """Which side of the edge u -> v the point (px, py) lies on in (x, y), +1 left, -1 right, as if it
    were moved by (-e, -e^2): computed from the lower-numbered vertex so that the two triangles sharing
    the edge get exactly opposite answers; 0 only for an edge seen end-on (a vertical edge)."""
    flip = 1
    if u > v:
        u, v = v, u
        flip = -1
    ax, ay = vertices[u, 0], vertices[u, 1]
    ex, ey = vertices[v, 0] - ax, vertices[v, 1] - ay
    s = ex * (py - ay) - ey * (px - ax)
    if s > 0.0:
        return flip
    if s < 0.0:
        return -flip
    # on the edge's line: the moved point's side, ey e - ex e^2
    if ey > 0.0:
        return flip
    if ey < 0.0:
        return -flip
    if ex < 0.0:
        return flip
    if ex > 0.0:
        return -flip
    return 0


@nb.njit(cache=True, inline="always")
def _winding(vertices, faces, triangles, first, last, px, py, pz):
    """The signed count of the triangles triangles[first:last] crossed by the ray up from (px, py, pz)."""
    winding = 0
    for k in range(first, last):
        t = triangles[k]
        va, vb, vc = faces[t, 0], faces[t, 1], faces[t, 2]
        s0 = _side(vertices, va, vb, px, py)
        if s0 == 0 or _side(vertices, vb, vc, px, py) != s0 or _side(vertices, vc, va, px, py) != s0:
            continue
        # the height of the crossing over the point, (wa dza + wb dzb + wc dzc) / total from barycentric
        # weights, with the vertices' heights taken from the point's (exact where they are close) so that
        # a face at the point's height gives exactly 0
        ax, ay = vertices[va, 0], vertices[va, 1]
        bx, by = vertices[vb, 0], vertices[vb, 1]
        cx, cy = vertices[vc, 0], vertices[vc, 1]
        wa = (cx - bx) * (py - by) - (cy - by) * (px - bx)
        wb = (ax - cx) * (py - cy) - (ay - cy) * (px - cx)
        wc = (bx - ax) * (py - ay) - (by - ay) * (px - ax)
        total = wa + wb + wc
        rise = wa * (vertices[va, 2] - pz) + wb * (vertices[vb, 2] - pz) + wc * (vertices[vc, 2] - pz)
        # a crossing at the point's own height counts as above it: the point is moved down
        if (total > 0.0 and rise >= 0.0) or (total < 0.0 and rise <= 0.0):
            winding += s0
    return winding


@nb.njit(cache=True)
def _slabs(vertices, faces, origin, size, nx, ny, start, triangles):
    """Per column, the z-ranges its triangles cover, merged into disjoint sorted slabs (low, high), and
    the winding number in each gap between them (below the first, between, above the last): a gap is a
    box with no surface in it, so one ray from the column's centre gives its winding for every point."""
    zlow = np.empty(len(faces))
    zhigh = np.empty(len(faces))
    for t in range(len(faces)):
        za, zb, zc = vertices[faces[t, 0], 2], vertices[faces[t, 1], 2], vertices[faces[t, 2], 2]
        zlow[t] = min(za, min(zb, zc))
        zhigh[t] = max(za, max(zb, zc))
    slab_start = np.zeros(nx * ny + 1, dtype=np.int64)
    low = np.empty(len(triangles))
    high = np.empty(len(triangles))
    gap = np.zeros(len(triangles) + nx * ny, dtype=np.int64)
    m = 0
    for c in range(nx * ny):
        first, last = start[c], start[c + 1]
        slab_start[c] = m
        if last > first:
            mine = triangles[first:last]
            order = np.argsort(zlow[mine])
            lo, hi = zlow[mine[order[0]]], zhigh[mine[order[0]]]
            for k in range(1, len(order)):
                t = mine[order[k]]
                if zlow[t] > hi:
                    low[m], high[m] = lo, hi
                    m += 1
                    lo, hi = zlow[t], zhigh[t]
                else:
                    hi = max(hi, zhigh[t])
            low[m], high[m] = lo, hi
            m += 1
            cx = origin[0] + (c // ny + 0.5) * size
            cy = origin[1] + (c % ny + 0.5) * size
            base = slab_start[c] + c
            gap[base] = _winding(vertices, faces, triangles, first, last, cx, cy, low[slab_start[c]] - 1.0)
            for g in range(slab_start[c] + 1, m):
                gap[base + g - slab_start[c]] = _winding(vertices, faces, triangles, first, last, cx, cy,
                                                         0.5 * (high[g - 1] + low[g]))
    slab_start[nx * ny] = m
    return slab_start, low[:m].copy(), high[:m].copy(), gap[:m + nx * ny].copy()


@nb.njit(cache=True, parallel=True)
def _inside(points, vertices, faces, origin, size, shape, start, triangles, slab_start, low, high, gap):
    nx, ny = shape[0], shape[1]
    out = np.zeros(len(points), dtype=np.bool_)
    for p in nb.prange(len(points)):
        px, py, pz = points[p, 0], points[p, 1], points[p, 2]
        fx = (px - origin[0]) / size
        fy = (py - origin[1]) / size
        if not (fx >= 0.0 and fy >= 0.0):
            continue
        i = min(int(np.floor(fx)), nx - 1)
        j = min(int(np.floor(fy)), ny - 1)
        c = i * ny + j
        first, last = slab_start[c], slab_start[c + 1]
        if first == last:
            continue
        # the slab or gap of the column that holds pz: a gap's winding is known, a slab's is counted
        g = first + np.searchsorted(low[first:last], pz, side="right")
        if g > first and pz <= high[g - 1]:
            out[p] = _winding(vertices, faces, triangles, start[c], start[c + 1], px, py, pz) > 0
        else:
            out[p] = gap[g + c] > 0
    return out


@nb.njit(cache=True, inline="always")
def _closest_on_triangle(px, py, pz, a, b, c):
    """The point of triangle (a, b, c) nearest to p (Ericson, Real-Time Collision Detection, 5.1.5)."""
    abx, aby, abz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    acx, acy, acz = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    apx, apy, apz = px - a[0], py - a[1], pz - a[2]
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return a[0], a[1], a[2]
    bpx, bpy, bpz = px - b[0], py - b[1], pz - b[2]
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return b[0], b[1], b[2]
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        t = d1 / (d1 - d3)
        return a[0] + t * abx, a[1] + t * aby, a[2] + t * abz
    cpx, cpy, cpz = px - c[0], py - c[1], pz - c[2]
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return c[0], c[1], c[2]
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        t = d2 / (d2 - d6)
        return a[0] + t * acx, a[1] + t * acy, a[2] + t * acz
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return b[0] + t * (c[0] - b[0]), b[1] + t * (c[1] - b[1]), b[2] + t * (c[2] - b[2])
    denominator = 1.0 / (va + vb + vc)
    v = vb * denominator
    w = vc * denominator
    return a[0] + abx * v + acx * w, a[1] + aby * v + acy * w, a[2] + abz * v + acz * w


@nb.njit(cache=True)
def closest_surface_points(points, vertices, faces, reach):
    """The point of the surface nearest to each point within `reach` of it (the point itself where none is):
    the triangles binned, by their boxes widened by `reach`, into cells `reach` wide, so each point tests only
    its own cell's."""
    lo = np.empty(3)
    hi = np.empty(3)
    for a in range(3):
        lo[a] = vertices[:, a].min() - reach
        hi[a] = vertices[:, a].max() + reach
    n_cells = np.empty(3, dtype=np.int64)
    for a in range(3):
        n_cells[a] = max(1, int(np.ceil((hi[a] - lo[a]) / reach)))
    total = n_cells[0] * n_cells[1] * n_cells[2]
    counts = np.zeros(total + 1, dtype=np.int64)
    for pass_ in range(2):
        fill = counts[:total].copy() if pass_ == 1 else counts[:total]
        if pass_ == 1:
            entries = np.empty(counts[total], dtype=np.int64)
        for t in range(faces.shape[0]):
            first = np.empty(3, dtype=np.int64)
            last = np.empty(3, dtype=np.int64)
            for a in range(3):
                low = min(vertices[faces[t, 0], a], vertices[faces[t, 1], a], vertices[faces[t, 2], a]) - reach
                high = max(vertices[faces[t, 0], a], vertices[faces[t, 1], a], vertices[faces[t, 2], a]) + reach
                first[a] = min(n_cells[a] - 1, max(0, int((low - lo[a]) / reach)))
                last[a] = min(n_cells[a] - 1, max(0, int((high - lo[a]) / reach)))
            for i in range(first[0], last[0] + 1):
                for j in range(first[1], last[1] + 1):
                    for k in range(first[2], last[2] + 1):
                        cell = i + n_cells[0] * (j + n_cells[1] * k)
                        if pass_ == 0:
                            counts[cell + 1] += 1
                        else:
                            entries[fill[cell]] = t
                            fill[cell] += 1
        if pass_ == 0:
            for cell in range(total):
                counts[cell + 1] += counts[cell]
    out = points.copy()
    for p in range(points.shape[0]):
        cell_index = np.empty(3, dtype=np.int64)
        outside = False
        for a in range(3):
            c = int(np.floor((points[p, a] - lo[a]) / reach))
            if c < 0 or c >= n_cells[a]:
                outside = True
            cell_index[a] = c
        if outside:
            continue
        cell = cell_index[0] + n_cells[0] * (cell_index[1] + n_cells[1] * cell_index[2])
        best = reach * reach
        for s in range(counts[cell], counts[cell + 1]):
            t = entries[s]
            qx, qy, qz = _closest_on_triangle(points[p, 0], points[p, 1], points[p, 2], vertices[faces[t, 0]],
                                              vertices[faces[t, 1]], vertices[faces[t, 2]])
            gap = (qx - points[p, 0]) ** 2 + (qy - points[p, 1]) ** 2 + (qz - points[p, 2]) ** 2
            if gap < best:
                best = gap
                out[p, 0], out[p, 1], out[p, 2] = qx, qy, qz
    return out
