"""Errors a user can act on.

A :class:`UserError` carries a message that names the problem and the fix; the CLI
prints it without a traceback and exits with status 2.  Everything else is a bug.
"""


class UserError(Exception):
    """A problem in the user's input (case file, option, folder), with its fix."""


class CaseError(UserError):
    """A case file or dict that does not follow the schema (see docs/case-file.md)."""


class StabilityError(UserError):
    """The simulation went unstable; the message says what failed, when, and why."""


class CapacityError(UserError):
    """A fixed-size buffer (neighbour list) overflowed; the message gives the option to raise."""


class Interrupted(KeyboardInterrupt):
    """The run was stopped by a signal (SIGINT or SIGTERM); ``signal_number`` says which.
    The CLI exits with 128 + that number, as a shell reports a process a signal ended."""

    def __init__(self, signal_number: int, message: str = ""):
        super().__init__(message)
        self.signal_number = signal_number
