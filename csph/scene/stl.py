"""Moulds from closed triangulated surfaces (STL, or any surface meshio reads).

The surface is read with meshio, scaled and moved as the case says, and checked: every edge must be
shared by exactly two triangles (closed), the enclosed volume must be positive (normals pointing out
of the solid's inside), and the mould must span a sensible number of particles (a mould drawn in
millimetres and read as metres spans a thousand times too many).

Inside and outside (`Surface.inside`) come from the winding number along a vertical ray: the triangles
a ray from the point up along +z crosses, each counted +1 where the ray leaves the enclosed volume
(the outward normal points up) and -1 where it enters, 1 inside a closed surface and 0 outside. The triangles are binned once per
surface into a uniform grid of columns in (x, y) (about one column per triangle), so a point meets
only the few triangles above its column: the cost is points x (triangles per column), not points x
triangles, and a mould of 10^5 facets costs about as much per point as one of 10^3 (`column_grid`:
in each column, a point between the slabs its triangles span is looked up by a binary search). A
point on the projection of an edge or a vertex is decided as if it were moved by an infinitesimal
(-e, -e^2) in (x, y); each edge's side is computed once from its two vertices in index order, so the
two triangles that share an edge always put the point on opposite sides of it and a ray through an
edge or a vertex is counted once. A point exactly on the surface is decided as if it were moved down,
then by (-e, -e^2): inside on a face whose outward normal points up, and on a vertical face whose
normal points to +x (or, along y, to +y); outside on the others. Off the surface this agrees with the
generalised winding number (`winding_number`, the solid angle the surface subtends over 4 pi; points
x triangles, kept as the reference), which on the surface is not defined; the shipped mould's
lattice at d0 = 2 mm, which lies on its faces at x = 25 mm and z = 15 mm (to round-off), facing +x
and +z, comes out the same by both.

Walls are built on the lattice of spacing d0 aligned with the mould's lower corner: the lattice points
outside the cavity within `layers` spacings of an inside point become wall particles (for `fluid:
inside`; the roles swap for an obstacle), so straight walls aligned with the lattice come out as the
paper's straight walls, d0 apart across and along, and other surfaces as a staircase within d0/2 of
the surface.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from csph.errors import CaseError


class Surface:
    """A checked closed surface: `vertices` (m, 3) [m] and `faces` (k, 3) (vertex indices, normals out of
    the solid), with its column grid for `inside`, built on first use and kept (not pickled: a process
    that receives the surface builds its own)."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        self.vertices = np.ascontiguousarray(vertices, dtype=np.float64)
        self.faces = np.ascontiguousarray(faces, dtype=np.int64)
        self._columns = None

    def __getstate__(self):
        return {"vertices": self.vertices, "faces": self.faces, "_columns": None}

    @property
    def volume(self) -> float:
        """The enclosed volume [m^3]."""
        return enclosed_volume(self.vertices, self.faces)

    @property
    def columns(self) -> tuple:
        """The column grid (csph.scene.stl.column_grid), built once."""
        if self._columns is None:
            self._columns = column_grid(self.vertices, self.faces)
        return self._columns

    def inside(self, points: np.ndarray) -> np.ndarray:
        """Mask of the points (n, 3) inside the closed surface (module docstring)."""
        from csph.scene.stl_columns import _inside

        points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        return _inside(points, self.vertices, self.faces, *self.columns)


def read_surface(wall, index: int, d0: float) -> Surface:
    """The checked Surface of an StlWall, in metres."""
    import meshio

    path = Path(wall.file)
    where = f"walls.{index}.file"
    if not path.is_file():
        raise CaseError([f"{where}: no such file {str(path)!r}; give the path of a closed surface (STL), absolute or "
                         f"relative to the case file"])
    try:
        with warnings.catch_warnings():
            # meshio's binary-or-ASCII sniffing overflows harmlessly on ASCII files
            warnings.simplefilter("ignore", RuntimeWarning)
            mesh = meshio.read(path)
    except Exception as e:  # meshio raises many kinds for a file it cannot parse
        raise CaseError([f"{where}: {str(path)!r} is not a surface meshio can read ({e}); give an STL file"]) from None
    triangles = [c.data for c in mesh.cells if c.type == "triangle"]
    if not triangles:
        raise CaseError([f"{where}: {str(path)!r} holds no triangles; give a triangulated closed surface"])
    faces = np.concatenate(triangles).astype(np.int64)
    shift = np.zeros(3) if wall.translate is None else np.asarray(wall.translate, dtype=float)
    vertices = np.asarray(mesh.points, dtype=float)[:, :3] * wall.scale + shift
    # STL repeats the vertices of every triangle: merge coincident ones so that edges can be matched
    key = np.round(vertices / (1e-9 * max(np.ptp(vertices, axis=0).max(), 1e-300))).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    vertices = vertices[first]
    faces = inverse.reshape(-1)[faces]
    faces = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])]
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    if np.any(counts != 2):
        open_edges = int(np.count_nonzero(counts == 1))
        raise CaseError([f"{where}: the surface in {str(path)!r} is not closed ({open_edges} edges belong to one "
                         f"triangle only, {int(np.count_nonzero(counts > 2))} to more than two); a mould must be a "
                         f"closed, manifold surface: repair it (e.g. fill holes in the CAD tool) and export again"])
    # a consistently oriented closed surface runs along each edge once each way; two triangles that run along
    # an edge the same way face opposite sides, so the inside test and the mirror walls' normals go wrong there
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    _, edge_of, runs = np.unique(directed, axis=0, return_inverse=True, return_counts=True)
    disagreeing = runs[edge_of.reshape(-1)] > 1
    if np.any(disagreeing):
        flipped = np.unique(np.flatnonzero(disagreeing) % len(faces))
        raise CaseError([f"{where}: the surface in {str(path)!r} is not consistently oriented: {len(flipped)} of its "
                         f"{len(faces)} triangles meet a neighbour whose vertices run the same way along their "
                         f"common edge, so one of the two faces inwards; make the normals consistent (e.g. unify or "
                         f"recalculate the normals outwards in the CAD or mesh tool) and export again"])
    volume = enclosed_volume(vertices, faces)
    if volume <= 0.0:
        raise CaseError([f"{where}: the surface in {str(path)!r} encloses a negative volume ({volume:.4g} m^3): its "
                         f"normals point inwards; flip the triangles' orientation (or the normals) in the CAD tool"])
    extent = float(np.ptp(vertices, axis=0).max())
    if extent / d0 > 5000:
        raise CaseError([f"{where}: the mould is {extent:.4g} m across, {extent / d0:.0f} particle spacings: is it in "
                         f"millimetres? set walls.{index}.scale: 0.001 (the surface's units to metres)"])
    if extent / d0 < 3:
        raise CaseError([f"{where}: the mould is {extent:.4g} m across, only {extent / d0:.2g} particle spacings; is "
                         f"it in metres while the case is in millimetres, or is particles.spacing too coarse? set "
                         f"walls.{index}.scale or refine the spacing"])
    return Surface(vertices, faces)


def enclosed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Volume a closed surface encloses (divergence theorem); negative when its normals point inwards."""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def stl_surfaces(case) -> dict:
    """The checked Surface of every STL wall of a case, by wall index."""
    from csph.case.schema import StlWall

    return {i: read_surface(w, i, case.particles.spacing) for i, w in enumerate(case.walls) if isinstance(w, StlWall)}


def winding_number(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Generalised winding number of a closed surface at each point: 1 inside, 0 outside, 1/2 on it. The
    work is points x triangles (in chunks of about 4 million pairs): the reference `Surface.inside` is
    tested against, not what csph runs on a scene."""
    a0, b0, c0 = (vertices[faces[:, k]] for k in range(3))
    chunk = max(16, int(4_000_000 // max(len(faces), 1)))
    out = np.empty(len(points))
    for lo in range(0, len(points), chunk):
        p = points[lo:lo + chunk, None, :]
        a, b, c = a0[None] - p, b0[None] - p, c0[None] - p
        la, lb, lc = (np.sqrt((v * v).sum(axis=-1)) for v in (a, b, c))
        det = np.einsum("pti,pti->pt", a, np.cross(b, c))
        den = (la * lb * lc + np.einsum("pti,pti->pt", a, b) * lc + np.einsum("pti,pti->pt", b, c) * la
               + np.einsum("pti,pti->pt", c, a) * lb)
        out[lo:lo + chunk] = np.arctan2(det, den).sum(axis=1) / (2.0 * np.pi)
    return out


def stl_wall_particles(surface: Surface, fluid: str, d0: float, layers: int) -> np.ndarray:
    """Wall particle positions (n, 3) of a checked Surface whose fluid side is `fluid`."""
    vertices = surface.vertices
    lo = vertices.min(axis=0)
    hi = vertices.max(axis=0)
    thickness = layers * d0
    # the lattice (i + 1/2) d0 from the mould's lower corner, extended by the wall thickness
    start = lo - (np.ceil(thickness / d0) + 1) * d0
    counts = np.ceil((hi - start + thickness + d0) / d0).astype(int) + 1
    axes = [start[a] + (np.arange(counts[a]) + 0.5) * d0 for a in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    inside = surface.inside(grid.reshape(-1, 3)).reshape(grid.shape[:3])
    fluid_side = inside if fluid == "inside" else ~inside
    # the solid side within `layers` lattice steps (Euclidean) of the fluid side
    near = np.zeros_like(fluid_side)
    reach = int(layers)
    for i in range(-reach, reach + 1):
        for j in range(-reach, reach + 1):
            for k in range(-reach, reach + 1):
                if i * i + j * j + k * k > (reach + 0.5) ** 2:
                    continue
                near |= np.roll(np.roll(np.roll(fluid_side, i, 0), j, 1), k, 2)
    solid = ~fluid_side & near
    return grid[solid]


def stl_fluid_side(points: np.ndarray, surface: Surface, fluid: str) -> np.ndarray:
    """Mask of the points on the fluid side of the surface."""
    inside = surface.inside(points)
    return inside if fluid == "inside" else ~inside


def column_grid(vertices: np.ndarray, faces: np.ndarray, per_triangle: float = 1.0) -> tuple:
    """(origin (2,), cell size, shape (nx, ny), start (nx ny + 1,), triangles, slab_start (nx ny + 1,),
    low, high, gap): the triangles binned by their (x, y) bounding boxes into a uniform grid of columns,
    about `per_triangle` columns per triangle; column c's triangles are triangles[start[c]:start[c + 1]].
    A triangle seen edge-on from above (a vertical face) is binned too: no ray crosses it, but it bounds
    its columns' slabs. Where long triangles would span so many columns that the grid holds more than
    16 entries per triangle, the columns are widened until it does not. Column c's slabs, the merged
    z-ranges of its triangles, are low/high[slab_start[c]:slab_start[c + 1]], and the winding number in
    the gap below slab k (or above the last) is gap[k + c]: a point in a gap is looked up by a binary
    search, only a point in a slab counts the crossings of its ray."""
    a, b, c = (vertices[faces[:, k], :2] for k in range(3))
    lo = vertices[:, :2].min(axis=0)
    extent = np.maximum(vertices[:, :2].max(axis=0) - lo, 1e-300)
    low = np.minimum(np.minimum(a, b), c)
    high = np.maximum(np.maximum(a, b), c)
    size = np.sqrt(extent[0] * extent[1] / max(per_triangle * len(faces), 1.0))
    size = max(size, extent.max() / 4096.0)
    while True:
        shape = np.minimum(np.floor(extent / size).astype(np.int64) + 1, 4096)
        first = np.minimum(np.floor((low - lo) / size).astype(np.int64), shape - 1)
        last = np.minimum(np.floor((high - lo) / size).astype(np.int64), shape - 1)
        entries = int(np.prod(last - first + 1, axis=1).sum())
        if entries <= 16 * max(len(faces), 1) or shape.max() == 1:
            break
        size *= 1.5
    from csph.scene.stl_columns import _bin_columns, _slabs  # numba: only where a mould is built or queried

    start, triangles = _bin_columns(first, last, int(shape[0]), int(shape[1]), entries)
    origin = lo.astype(np.float64)
    slabs = _slabs(vertices, faces, origin, float(size), int(shape[0]), int(shape[1]), start, triangles)
    return (origin, float(size), shape, start, triangles, *slabs)
