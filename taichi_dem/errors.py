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


def describe_os_error(exc: OSError, resume_hint: str = "") -> str:
    """One line for a file that could not be written or read: the path, the system's
    reason, and what to do (``resume_hint``, e.g. how to continue, is appended)."""
    import errno

    where = f"{exc.filename}: " if exc.filename is not None else ""
    line = f"{where}{exc.strerror or exc}"
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        line += "; free space on that disk (or give --out a folder on another disk)"
    elif exc.errno == errno.EFBIG:
        line += "; the file outgrew the largest file allowed here (ulimit -f, or the file system's limit)"
    elif exc.errno == errno.EROFS:
        line += "; the file system is read-only: give --out a folder on a writable disk"
    elif exc.errno in (errno.EACCES, errno.EPERM):
        line += "; give --out a folder you may write to"
    return line + (f", {resume_hint}" if resume_hint else "")
