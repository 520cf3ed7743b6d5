"""The concrete operator edits: class vocabulary, segment labels, frame labels, features."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from .commands import Command
from .store import now_ns

if TYPE_CHECKING:
    from .session import Session


@dataclass
class AddClass(Command):
    name: str
    color: str = "#ffcc00"
    class_id: int | None = None

    @property
    def text(self) -> str:
        return f"add class {self.name}"

    def do(self, s: "Session") -> None:
        with s.store.transaction() as c:
            ord_ = c.execute("SELECT COALESCE(MAX(ord), -1) + 1 FROM classes").fetchone()[0]
            if self.class_id is None:
                self.class_id = c.execute("INSERT INTO classes(name, color, ord) VALUES (?,?,?)",
                                          (self.name, self.color, ord_)).lastrowid
            else:
                c.execute("INSERT INTO classes(id, name, color, ord) VALUES (?,?,?,?)",
                          (self.class_id, self.name, self.color, ord_))
            s.store.log_event("add_class", {"id": self.class_id, "name": self.name})
        s.events.classes_changed.emit()

    def undo(self, s: "Session") -> None:
        with s.store.transaction() as c:
            c.execute("DELETE FROM classes WHERE id=?", (self.class_id,))
            s.store.log_event("remove_class", {"id": self.class_id})
        s.events.classes_changed.emit()


@dataclass
class RenameClass(Command):
    class_id: int
    name: str
    old: str | None = None
    text: str = "rename class"

    def do(self, s: "Session") -> None:
        with s.store.transaction() as c:
            self.old = c.execute("SELECT name FROM classes WHERE id=?", (self.class_id,)).fetchone()[0]
            c.execute("UPDATE classes SET name=? WHERE id=?", (self.name, self.class_id))
            s.store.log_event("rename_class", {"id": self.class_id, "name": self.name})
        s.events.classes_changed.emit()

    def undo(self, s: "Session") -> None:
        with s.store.transaction() as c:
            c.execute("UPDATE classes SET name=? WHERE id=?", (self.old, self.class_id))
            s.store.log_event("rename_class", {"id": self.class_id, "name": self.old})
        s.events.classes_changed.emit()


@dataclass
class LabelSegments(Command):
    """Give segments a class (or None to clear). source: operator | propagated | suggested-accepted."""

    segment_ids: list[int]
    class_id: int | None
    source: str = "operator"
    confidence: float | None = None
    _before: dict = field(default_factory=dict, repr=False)

    @property
    def text(self) -> str:
        return f"label {len(self.segment_ids)} segment(s)"

    def _frames(self, c) -> set[int]:
        q = ",".join("?" * len(self.segment_ids))
        return {r[0] for r in c.execute(f"SELECT frame_idx FROM segments WHERE id IN ({q})", self.segment_ids)}

    def do(self, s: "Session") -> None:
        with s.store.transaction() as c:
            self._before = {}
            for sid in self.segment_ids:
                self._before[sid] = c.execute(
                    "SELECT class_id, source, confidence, t_made FROM segment_labels WHERE segment_id=?", (sid,)).fetchone()
                if self.class_id is None:
                    c.execute("DELETE FROM segment_labels WHERE segment_id=?", (sid,))
                else:
                    c.execute("INSERT OR REPLACE INTO segment_labels VALUES (?,?,?,?,?)",
                              (sid, self.class_id, self.source, self.confidence, now_ns()))
            s.store.log_event("label_segments", {"ids": self.segment_ids, "class_id": self.class_id, "source": self.source})
            frames = self._frames(c)
        for f in sorted(frames):
            s.events.segment_labels_changed.emit(f)

    def undo(self, s: "Session") -> None:
        with s.store.transaction() as c:
            for sid, row in self._before.items():
                c.execute("DELETE FROM segment_labels WHERE segment_id=?", (sid,))
                if row is not None:
                    c.execute("INSERT INTO segment_labels VALUES (?,?,?,?,?)", (sid, *row))
            s.store.log_event("unlabel_segments", {"ids": self.segment_ids})
            frames = self._frames(c)
        for f in sorted(frames):
            s.events.segment_labels_changed.emit(f)


@dataclass
class SetFrameInformative(Command):
    """Mark a frame informative (True), not informative (False) or clear the label (None)."""

    frame_idx: int
    informative: bool | None
    source: str = "operator"
    _before: tuple | None = field(default=None, repr=False)
    text: str = "label frame"

    def _write(self, c, value, source) -> None:
        c.execute("DELETE FROM frame_labels WHERE frame_idx=?", (self.frame_idx,))
        if value is not None:
            c.execute("INSERT INTO frame_labels VALUES (?,?,?,?)", (self.frame_idx, int(value), source, now_ns()))

    def do(self, s: "Session") -> None:
        with s.store.transaction() as c:
            self._before = c.execute("SELECT informative, source FROM frame_labels WHERE frame_idx=?",
                                     (self.frame_idx,)).fetchone()
            self._write(c, self.informative, self.source)
            s.store.log_event("frame_label", {"frame": self.frame_idx, "informative": self.informative})
        s.events.frame_labels_changed.emit(self.frame_idx)

    def undo(self, s: "Session") -> None:
        with s.store.transaction() as c:
            b = self._before
            self._write(c, None if b is None else bool(b[0]), b[1] if b else self.source)
            s.store.log_event("frame_label_undo", {"frame": self.frame_idx})
        s.events.frame_labels_changed.emit(self.frame_idx)


@dataclass
class SetFrameFeatures(Command):
    """Replace the clicked features of a frame: [(feature_id|None, r, theta), ...]."""

    frame_idx: int
    features: list[tuple[int | None, float, float]]
    annotate_ms: float | None = None
    _before: list = field(default_factory=list, repr=False)
    text: str = "annotate features"

    def _write(self, c, feats, ms) -> None:
        c.execute("DELETE FROM features WHERE frame_idx=?", (self.frame_idx,))
        t = now_ns()
        c.executemany("INSERT INTO features(frame_idx, feature_id, r, theta, t_made, annotate_ms) VALUES (?,?,?,?,?,?)",
                      [(self.frame_idx, fid, float(r), float(th), t, ms) for fid, r, th in feats])

    def do(self, s: "Session") -> None:
        with s.store.transaction() as c:
            self._before = c.execute("SELECT feature_id, r, theta, annotate_ms FROM features WHERE frame_idx=? ORDER BY id",
                                     (self.frame_idx,)).fetchall()
            self._write(c, self.features, self.annotate_ms)
            s.store.log_event("features", {"frame": self.frame_idx, "n": len(self.features)})
        s.events.features_changed.emit(self.frame_idx)

    def undo(self, s: "Session") -> None:
        with s.store.transaction() as c:
            ms = self._before[0][3] if self._before else None
            self._write(c, [(b[0], b[1], b[2]) for b in self._before], ms)
            s.store.log_event("features_undo", {"frame": self.frame_idx})
        s.events.features_changed.emit(self.frame_idx)
