"""Which exceptions are the user's problem (bad file, bad argument) and how to say them in one line."""

from __future__ import annotations

import sqlite3


def user_message(e: BaseException) -> str | None:
    """One line for errors caused by input; None for bugs (which should surface as tracebacks in logs)."""
    from .session.store import SessionError
    from .sonar.frame import FrameError
    if isinstance(e, (SessionError, FrameError)):
        return str(e)
    if isinstance(e, KeyError):
        return str(e.args[0]) if e.args else "not found"
    if isinstance(e, FileExistsError):
        return f"{e.filename}: {e.strerror or 'already exists'}"
    if isinstance(e, FileNotFoundError):
        return f"{e.filename}: no such file"
    if isinstance(e, PermissionError):
        return f"{e.filename}: permission denied"
    if isinstance(e, (OSError, ValueError, sqlite3.Error)):
        return str(e).splitlines()[0] if str(e) else type(e).__name__
    from .sim.runner import Cancelled
    if isinstance(e, Cancelled):
        return str(e)
    return None
