"""Session: model, commands, store and frame storage."""

from .commands import Command, CommandStack
from .frames import FrameStore, register_source_kind
from .operator_commands import AddClass, LabelSegments, RenameClass, SetFrameFeatures, SetFrameInformative
from .session import ClassDef, Session, SessionEvents
from .store import SCHEMA_VERSION, SessionError, SessionStore

__all__ = [
    "AddClass", "ClassDef", "Command", "CommandStack", "FrameStore", "LabelSegments", "RenameClass",
    "SCHEMA_VERSION", "Session", "SessionError", "SessionEvents", "SessionStore", "SetFrameFeatures",
    "SetFrameInformative", "register_source_kind",
]
