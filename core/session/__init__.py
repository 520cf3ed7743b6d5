"""Session: model, commands, store and frame storage."""

from .commands import Command, CommandStack
from .frames import FrameStore, register_source_kind
from .commands import Compound
from .drawn_segments import BrushSegment, DeleteDrawnSegment, DrawSegment, JoinSegments, RedrawSegment, SplitSegment
from .operator_commands import (AddClass, DeleteClass, EditClass, LabelSegments, ProposeFrame, RenameClass,
                                ResolveProposal, SetFrameFeatures, SetFrameInformative, SetRangeScale)
from .marks import AddMark, DeleteMark, EditMark, Mark
from .mounting import SetMounting, mounting_from_user
from .provenance import TRAINING_SOURCES, LabelSource, SegmentOrigin, WeightsId
from .session import ClassDef, Session, SessionEvents
from .store import SCHEMA_VERSION, SessionError, SessionStore

__all__ = [
    "AddMark", "DeleteMark", "EditMark", "Mark", "SetMounting", "mounting_from_user",
    "AddClass", "BrushSegment", "ClassDef", "Command", "CommandStack", "Compound", "DeleteClass", "DeleteDrawnSegment", "DrawSegment", "JoinSegments", "RedrawSegment", "SplitSegment", "SegmentOrigin", "EditClass", "FrameStore",
    "LabelSegments", "LabelSource", "ProposeFrame", "RenameClass", "ResolveProposal", "TRAINING_SOURCES", "WeightsId",
    "SCHEMA_VERSION", "Session", "SessionError", "SessionEvents", "SessionStore", "SetFrameFeatures",
    "SetFrameInformative", "SetRangeScale", "register_source_kind",
]
