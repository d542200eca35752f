"""Whether this process is one of several MPI ranks, and the communicator for it.

`mpiexec -n N csph run case.yaml` starts N copies of csph. Each learns from the launcher's environment
(PMI_SIZE from MPICH and Intel MPI, OMPI_COMM_WORLD_SIZE from Open MPI) that it is one of N, before
mpi4py is imported, so that a missing mpi4py is reported as such instead of N serial runs writing over
each other.
"""

from __future__ import annotations

import os

from csph.errors import CsphError

SIZE_VARIABLES = ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "MPI_LOCALNRANKS")
RANK_VARIABLES = ("PMI_RANK", "OMPI_COMM_WORLD_RANK", "MPI_LOCALRANKID")


def launched_ranks() -> tuple[int, int]:
    """(rank, size) from the launcher's environment; (0, 1) when not under mpiexec."""
    for size_name, rank_name in zip(SIZE_VARIABLES, RANK_VARIABLES):
        if size_name in os.environ:
            try:
                return int(os.environ.get(rank_name, "0")), int(os.environ[size_name])
            except ValueError:
                continue
    return 0, 1


class ParallelError(CsphError):
    """An error every rank meets alike; only rank 0 prints it."""

    collective = True


def communicator():
    """An MpiCommunicator when this process is one of several ranks, else a SerialCommunicator."""
    from csph.parallel.serial import SerialCommunicator

    rank, size = launched_ranks()
    if size <= 1:
        return SerialCommunicator()
    try:
        from mpi4py import MPI  # noqa: F401
    except ImportError:
        raise ParallelError(
            f"csph was started as one of {size} MPI ranks (mpiexec -n {size}), but mpi4py is not installed in "
            f"this Python, so the ranks cannot talk to each other. Install the MPI extra: "
            f'pip install -e ".[mpi]" (mpi4py and the mpich wheel), or run without mpiexec.') from None
    from csph.parallel.mpi import MpiCommunicator

    comm = MpiCommunicator()
    if comm.size <= 1:
        return SerialCommunicator()
    _share_threads(comm)
    return comm


def _share_threads(comm) -> None:
    """One machine's cores shared among its ranks, unless NUMBA_NUM_THREADS says otherwise."""
    if "NUMBA_NUM_THREADS" in os.environ:
        return
    import numba

    local = comm.comm.Split_type(comm.MPI.COMM_TYPE_SHARED)
    per_rank = max(1, (os.cpu_count() or 1) // local.Get_size())
    numba.set_num_threads(min(per_rank, numba.config.NUMBA_NUM_THREADS))
    local.Free()


def abort_job(exit_code: int) -> None:
    """End every rank of the job (one rank met an error of its own, which the others would wait on for
    ever); nothing to do where mpi4py is missing."""
    try:
        from mpi4py import MPI
    except ImportError:
        return
    MPI.COMM_WORLD.Abort(exit_code)
