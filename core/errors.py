"""Which exceptions are the user's problem, and how to say them in one line.

Expected problems caused by input (a bad file, a bad argument, a cancelled job) are raised as a
`UserError` subclass; their str() is one line naming the file or argument and the problem. Every
other exception is a bug: the CLI lets its traceback through, the window shows a dialog with the
traceback under "Details" and the path of the log file. Catching ValueError or KeyError wholesale
would hide exactly those bugs behind a tidy message, so only named types count.
"""

from __future__ import annotations


class UserError(Exception):
    """An expected problem with the user's input; str() is one line."""


class InputError(UserError, ValueError):
    """A value, argument or file content the user gave that cannot be used."""


class NotFound(UserError, KeyError):
    """A name the user gave (scenario, preset, network, policy) that does not exist."""

    def __str__(self) -> str:          # KeyError quotes its argument; a message reads better plain
        return str(self.args[0]) if self.args else "not found"


class Cancelled(UserError):
    """The user cancelled a long job; what it finished is kept, nothing half-made."""


def user_message(e: BaseException) -> str | None:
    """One line for errors caused by input; None for bugs (which must surface as tracebacks)."""
    if isinstance(e, UserError):
        return str(e).splitlines()[0] if str(e) else type(e).__name__
    if isinstance(e, (FileExistsError, FileNotFoundError, PermissionError, IsADirectoryError, NotADirectoryError)):
        if e.filename:
            return f"{e.filename}: {e.strerror or type(e).__name__}"
    return None
