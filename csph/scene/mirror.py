"""The mirror points of the wall particles (wall_particles.treatment: mirror, csph.sph.mirror_walls).

Each wall particle is first reflected across its own wall (a box's corner particle through the corner, a
round container's rim particle across both its side and its end), then, while it lies on the solid side of
any wall (two plane walls meeting at an edge), across that one too: so the mirror point of a particle in a
corner of several walls is its point reflection through the corner, and every mirror point lies in the
fluid's space. The particles keep the offset to their mirror point, which a moving wall carries along and
the pair loops' minimum image takes across periodic axes.
"""

from __future__ import annotations

import numpy as np

from csph.errors import CaseError

# reflections across other walls after a particle's own: enough for three walls meeting at a corner
SWEEPS = 3


def mirror_offsets(walls, owner: np.ndarray, wall_pos: np.ndarray, region, d0: float) -> np.ndarray:
    """(n, dim) offsets x_m - x_w from the wall particles `wall_pos` (the k-th of wall walls[owner[k]]) to their
    mirror points, which move with the particles (a moving block's with the block); a CaseError naming each
    wall whose type has no reflection."""
    mirrored = np.array(wall_pos, dtype=float)
    problems = []
    for k, g in enumerate(walls):
        mine = owner == k
        if not mine.any():
            continue
        reflected = g.reflect(mirrored[mine], region)
        if reflected is None:
            problems.append(f"{g.describe()}: wall_particles.treatment: mirror needs the mirror point of each wall "
                            f"particle, which a {g.type} wall does not give (its geometry has no reflect); set "
                            f"wall_particles.treatment: paper")
            continue
        mirrored[mine] = reflected
    if problems:
        raise CaseError(problems)
    tol = 1e-6 * d0
    for _ in range(SWEEPS):
        moved = False
        for g in walls:
            solid = g.solid_side(mirrored, tol, region)
            if solid.any():
                mirrored[solid] = g.reflect(mirrored[solid], region)
                moved = True
        if not moved:
            break
    return mirrored - wall_pos
