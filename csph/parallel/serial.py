"""The serial communicator: the interface the MPI one implements, with no halos and nothing to reduce."""

from __future__ import annotations

import numpy as np


class SerialCommunicator:
    rank = 0
    size = 1
    parallel = False

    def exchange_halo(self, state, fields, moving_only: bool = False) -> None:
        """Refresh halo copies of `fields`; a single process owns every particle and has none."""

    def any(self, flag: bool) -> bool:
        return bool(flag)

    def max_values(self, values) -> np.ndarray:
        return np.asarray(values, dtype=np.float64)

    def sum(self, value):
        return value

    def min(self, value: float) -> float:
        return value

    def mine(self, position: np.ndarray) -> np.ndarray:
        """Which of these points this rank owns: all of them."""
        return np.ones(len(position), dtype=bool)

    def barrier(self) -> None:
        pass

    def bcast(self, value):
        return value
