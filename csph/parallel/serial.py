"""The serial communicator: the interface the MPI one will implement, with no-op halos."""

from __future__ import annotations


class SerialCommunicator:
    rank = 0
    size = 1

    def exchange_halo(self, state, fields) -> None:
        """Refresh halo copies of `fields`; a single process owns every particle and has none."""

    def allreduce_max(self, value: float) -> float:
        return value

    def allreduce_min(self, value: float) -> float:
        return value

    def allreduce_sum(self, value):
        return value
