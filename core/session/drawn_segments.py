"""The operator's own segment: an outline drawn on the view around an object the segmenter missed.

It is operator work (SegmentOrigin.DRAWN): one undoable command stores it, re-segmenting the frame keeps
it, and once labelled it is training data like any other segment, for the namers and for the learned
segmenter taught from labelled segments (the pixels it holds are object, the frame's others background)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar

from .commands import Command
from .provenance import SegmentOrigin

if TYPE_CHECKING:
    from .session import Session


@dataclass
class DrawSegment(Command):
    """Store one drawn segment: (bbox JSON, n_px, packed mask, features JSON) as pipeline packs them."""

    frame_idx: int
    bbox: str
    n_px: int
    mask: bytes
    features: str
    segment_id: int | None = None      # kept from the first do, so redo brings back the same segment

    @property
    def text(self) -> str:
        return f"draw a segment on frame {self.frame_idx}"

    def do(self, s: "Session") -> None:
        with s.store.transaction() as c:
            self.segment_id = c.execute(
                "INSERT INTO segments(id, frame_idx, run_id, bbox, n_px, mask, features, origin) VALUES (?,?,?,?,?,?,?,?)",
                (self.segment_id, self.frame_idx, 0, self.bbox, self.n_px, self.mask, self.features,
                 SegmentOrigin.DRAWN.value)).lastrowid
            s.store.log_event("draw_segment", {"id": self.segment_id, "frame": self.frame_idx, "n_px": self.n_px})
        s.events.segments_changed.emit(self.frame_idx)

    def undo(self, s: "Session") -> None:
        with s.store.transaction() as c:
            labelled = c.execute("SELECT COUNT(*) FROM segment_labels WHERE segment_id=?", (self.segment_id,)).fetchone()[0]
            c.execute("DELETE FROM segment_labels WHERE segment_id=?", (self.segment_id,))
            c.execute("DELETE FROM segments WHERE id=?", (self.segment_id,))
            s.store.log_event("undraw_segment", {"id": self.segment_id, "frame": self.frame_idx})
        s.events.segments_changed.emit(self.frame_idx)
        if labelled:
            s.events.segment_labels_changed.emit(self.frame_idx)


@dataclass
class DeleteDrawnSegment(Command):
    """Take one drawn segment (and its label) away, wherever it sits in the history; undo puts both back.
    The segmenter's segments are refused: they come back whenever the frame is segmented again."""

    segment_id: int
    replaced: bool = False       # RedrawSegment's: an outline replaces it, whatever made it
    _row: tuple | None = None
    _label: tuple | None = None

    @property
    def text(self) -> str:
        return f"delete drawn segment {self.segment_id}"

    @property
    def frame_idx(self) -> int | None:
        return None if self._row is None else int(self._row[1])

    @property
    def had_label(self) -> bool:
        return self._label is not None

    def do(self, s: "Session") -> None:
        from ..errors import InputError
        with s.store.transaction() as c:
            row = c.execute("SELECT id, frame_idx, run_id, bbox, n_px, mask, features, origin FROM segments WHERE id=?",
                            (self.segment_id,)).fetchone()
            if row is None or (row[7] != SegmentOrigin.DRAWN.value and not self.replaced):
                raise InputError(f"segment {self.segment_id}: " + ("no such segment" if row is None else
                                 "only a drawn segment can be deleted (the segmenter's come back when the frame is segmented)"))
            self._row = row
            self._label = c.execute("SELECT * FROM segment_labels WHERE segment_id=?", (self.segment_id,)).fetchone()
            c.execute("DELETE FROM segment_labels WHERE segment_id=?", (self.segment_id,))
            c.execute("DELETE FROM segments WHERE id=?", (self.segment_id,))
            s.store.log_event("delete_drawn_segment", {"id": self.segment_id, "frame": row[1]})
        self._emit(s)

    def undo(self, s: "Session") -> None:
        with s.store.transaction() as c:
            c.execute("INSERT INTO segments(id, frame_idx, run_id, bbox, n_px, mask, features, origin) VALUES (?,?,?,?,?,?,?,?)",
                      self._row)
            if self._label is not None:
                c.execute("INSERT INTO segment_labels VALUES (?,?,?,?,?)", self._label)
            s.store.log_event("undelete_drawn_segment", {"id": self.segment_id, "frame": self._row[1]})
        self._emit(s)

    def _emit(self, s: "Session") -> None:
        s.events.segments_changed.emit(self._row[1])
        if self._label is not None:
            s.events.segment_labels_changed.emit(self._row[1])


@dataclass
class RedrawSegment(Command):
    """Replace a segment that leaks onto the floor or covers only part of its object by an outline the
    operator drew: the outline becomes a drawn segment carrying the class a person gave the old one, and
    the old one goes, the segmenter's too, so no suggestion accepted later can make its wrong pixels
    training data again (a frame that carries labels keeps its segments when segmented again). A
    machine's suggestion is not the operator's class: the outline starts unlabelled. One undo step."""

    event_kind: ClassVar[str] = "redraw_segment"     # the store's event log names the step so
    old_id: int
    draw: DrawSegment
    more: list[DrawSegment] = field(default_factory=list)     # SplitSegment's other parts
    also: list[int] = field(default_factory=list)             # JoinSegments' other segments, replaced too
    _steps: list = field(default_factory=list, repr=False)

    @property
    def text(self) -> str:
        return f"redraw segment {self.old_id}"

    @property
    def segment_id(self) -> int | None:
        return self.draw.segment_id

    @property
    def parts(self) -> list[DrawSegment]:
        return [self.draw, *self.more]

    def do(self, s: "Session") -> None:
        from ..errors import InputError
        from .operator_commands import LabelSegments
        from .provenance import LabelSource
        olds = [self.old_id, *self.also]
        with s.store.transaction() as c:
            person = None                   # the first of the old segments' classes a person gave
            for oid in olds:
                old = c.execute("SELECT frame_idx FROM segments WHERE id=?", (oid,)).fetchone()
                if old is None or int(old[0]) != self.draw.frame_idx:
                    raise InputError(f"segment {oid}: " + ("no such segment" if old is None else
                                     f"it lies on frame {old[0]}, the outline on frame {self.draw.frame_idx}"))
                label = c.execute("SELECT class_id, source FROM segment_labels WHERE segment_id=?", (oid,)).fetchone()
                if person is None and label is not None and LabelSource(label[1]).is_training:
                    person = int(label[0])
            if any(d.frame_idx != self.draw.frame_idx for d in self.more):
                raise InputError(f"segment {self.old_id}: its parts must lie on one frame")
            for d in self.parts:
                d.do(s)
            steps: list[Command] = [DeleteDrawnSegment(oid, replaced=True) for oid in olds]
            if person is not None:
                steps.append(LabelSegments([int(d.segment_id) for d in self.parts], person, LabelSource.OPERATOR))
            for step in steps:
                step.do(s)
            self._steps = steps
            s.store.log_event(self.event_kind, {"old": olds, "new": [d.segment_id for d in self.parts]})

    def undo(self, s: "Session") -> None:
        with s.store.transaction():
            for step in reversed(self._steps):
                step.undo(s)
            for d in reversed(self.parts):
                d.undo(s)


@dataclass
class SplitSegment(RedrawSegment):
    """Cut a segment that holds two things (an object and the floor it leaked onto, or two objects that
    touch) into its parts on either side of a line the operator drew: each part becomes a drawn segment
    carrying the class a person gave the whole, so the operator relabels the part that is something
    else (a number key) or deletes a floor leak (Delete). The whole goes, the segmenter's too. One undo step."""

    event_kind: ClassVar[str] = "split_segment"

    @property
    def text(self) -> str:
        return f"split segment {self.old_id}"


@dataclass
class JoinSegments(RedrawSegment):
    """Join pieces the segmenter cut one object into (old_id and also) into one drawn segment of all their
    cells, with the first class a person gave any of them. The pieces go, the segmenter's too. One undo step."""

    event_kind: ClassVar[str] = "join_segments"

    @property
    def text(self) -> str:
        return f"join segments {', '.join(str(i) for i in [self.old_id, *self.also])}"


@dataclass
class BrushSegment(RedrawSegment):
    """One dab (a click) or one stroke (a drag) of the round brush: a segment with a few cells too many
    (a rim of floor) or too few (a dim edge the rule left out) becomes a drawn segment of its cells with
    the brush's taken away or added, carrying the class a person gave it. The old one goes, the
    segmenter's too. One undo step a dab or a stroke."""

    erase: bool = False
    stroke: bool = False
    event_kind: ClassVar[str] = "brush_segment"

    @property
    def text(self) -> str:
        what = "a stroke " if self.stroke else ""
        return f"{'erase ' + what + 'from' if self.erase else 'paint ' + what + 'onto'} segment {self.old_id}"
