"""Errors that reach the user as a message and an exit code, never a traceback."""

from __future__ import annotations


class CsphError(Exception):
    """An error the user can fix; the CLI prints `str(error)` and exits with `exit_code`."""

    exit_code = 2
    # under MPI: True when every rank raises the same error at the same point (only rank 0 prints it,
    # and every rank exits with its code); False when it may be one rank's alone (it prints, and the
    # whole job is aborted, so that no rank waits for it for ever)
    collective = False

    def __init__(self, message: str):
        super().__init__(message)
        self.message = message


class CaseError(CsphError):
    """The case file is malformed or inconsistent. Carries every problem found."""

    exit_code = 2
    collective = True  # every rank reads the same case

    def __init__(self, messages: list[str]):
        self.messages = list(messages)
        super().__init__("\n".join(self.messages))


class OutputError(CsphError):
    """The output folder cannot be used as asked."""

    exit_code = 2


class InternalError(CsphError):
    """A fault in csph itself (an exception no check anticipated), reported as one paragraph with exit code 4;
    `csph --debug` or CSPH_DEBUG=1 adds the traceback, which a run also writes into its run.log."""

    exit_code = 4


class SimulationError(CsphError):
    """The simulation became unphysical (non-finite values, particles lost)."""

    exit_code = 3
