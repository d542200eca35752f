"""The argument groups the compiled pair loops share (NamedTuples, which numba passes as typed tuples).

Every pair loop visits the rows of a neighbour list (`NeighbourRows`) and finds its pairs by the kernel's
support and the minimum image (`KernelSupport`); the loops that sum volumes m_j / rho_j over the pairs read
the particles' `Particles`. What else a loop reads and writes comes in groups of its own module.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class NeighbourRows(NamedTuple):
    """The neighbour list (csph.sph.neighbours) and the rows the loop visits."""

    start: np.ndarray
    index: np.ndarray
    rows: int


class KernelSupport(NamedTuple):
    """The smoothing length and the periods of the branch-free minimum image (csph.sph.passes.period_arrays)."""

    h: float
    period: np.ndarray  # box length on periodic axes, 0 on open ones
    inverse_period: np.ndarray


class Particles(NamedTuple):
    """Where the particles are, what kind each is and its volume m / rho (rows: owned, then halo copies)."""

    position: np.ndarray  # (n, dim)
    density: np.ndarray
    mass: np.ndarray
    kind: np.ndarray
