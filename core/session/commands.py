"""Undoable operator commands, Qt-free (the shape of glue's core/command.py).

A command's do() and undo() each write to the store in one committed transaction and log
an event, so the disk always holds what the operator sees. The app maps its undo/redo menu
onto CommandStack; the stack itself lives in memory for the life of the session window.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING

from psygnal import Signal

if TYPE_CHECKING:
    from .session import Session


class Command(ABC):
    """One operator action. Subclasses keep what they need to undo themselves."""

    text: str = "edit"

    @abstractmethod
    def do(self, session: "Session") -> None: ...

    @abstractmethod
    def undo(self, session: "Session") -> None: ...


class Compound(Command):
    """Several commands as one operator action: one undo step (accepting a frame's propagated labels,
    deleting a class with its labels). Undone in reverse order."""

    def __init__(self, text: str, commands: list[Command]):
        self.text = text
        self.commands = list(commands)

    def do(self, session: "Session") -> None:
        for c in self.commands:
            c.do(session)

    def undo(self, session: "Session") -> None:
        for c in reversed(self.commands):
            c.undo(session)


class CommandStack:
    """Undo/redo history. `changed` fires after every push, undo, redo or clear."""

    changed = Signal()

    def __init__(self, session: "Session", limit: int = 1000):
        self._session = session
        self._undo: list[Command] = []
        self._redo: list[Command] = []
        self._limit = limit

    def _run(self, fn) -> None:
        """One operator action is one durable transaction (synchronous=FULL): all of it or none."""
        with self._session.store.transaction(durable=True):
            fn(self._session)

    def push(self, cmd: Command) -> Command:
        """Run the command and record it; an exception leaves the history (and the file) untouched."""
        self._run(cmd.do)
        self._undo.append(cmd)
        del self._undo[:-self._limit]
        self._redo.clear()
        self.changed.emit()
        return cmd

    def undo(self) -> Command | None:
        if not self._undo:
            return None
        cmd = self._undo[-1]
        self._run(cmd.undo)
        self._undo.pop()
        self._redo.append(cmd)
        self.changed.emit()
        return cmd

    def redo(self) -> Command | None:
        if not self._redo:
            return None
        cmd = self._redo[-1]
        self._run(cmd.do)
        self._redo.pop()
        self._undo.append(cmd)
        self.changed.emit()
        return cmd

    def clear(self) -> None:
        self._undo.clear()
        self._redo.clear()
        self.changed.emit()

    @property
    def can_undo(self) -> bool:
        return bool(self._undo)

    @property
    def can_redo(self) -> bool:
        return bool(self._redo)

    @property
    def undo_text(self) -> str:
        return self._undo[-1].text if self._undo else ""

    @property
    def redo_text(self) -> str:
        return self._redo[-1].text if self._redo else ""
