"""The concrete operator edits: class vocabulary, segment labels, frame labels, features, the proposal queue.

The stack runs each command in one durable transaction (commands.py); a command's own transactions
nest into it, so the file holds all of an action or none of it."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from .commands import Command
from .provenance import LabelSource
from .store import now_ns

if TYPE_CHECKING:
    from .session import Session


@dataclass
class AddClass(Command):
    name: str
    color: str = "#ffcc00"
    class_id: int | None = None
    dynamic: bool = False            # moving objects (fish, divers) are tracked, static ones merged on the map

    @property
    def text(self) -> str:
        return f"add class {self.name}"

    def do(self, s: "Session") -> None:
        with s.store.transaction() as c:
            ord_ = c.execute("SELECT COALESCE(MAX(ord), -1) + 1 FROM classes").fetchone()[0]
            if self.class_id is None:
                self.class_id = c.execute("INSERT INTO classes(name, color, ord, dynamic) VALUES (?,?,?,?)",
                                          (self.name, self.color, ord_, int(self.dynamic))).lastrowid
            else:
                c.execute("INSERT INTO classes(id, name, color, ord, dynamic) VALUES (?,?,?,?,?)",
                          (self.class_id, self.name, self.color, ord_, int(self.dynamic)))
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
class EditClass(Command):
    """Change a class's colour and whether it is dynamic (what the map and 3D pane do with it)."""

    class_id: int
    color: str | None = None
    dynamic: bool | None = None
    _before: tuple | None = field(default=None, repr=False)
    text: str = "edit class"

    def _set(self, s: "Session", color: str, dynamic: int) -> None:
        with s.store.transaction() as c:
            c.execute("UPDATE classes SET color=?, dynamic=? WHERE id=?", (color, dynamic, self.class_id))
            s.store.log_event("edit_class", {"id": self.class_id, "color": color, "dynamic": dynamic})
        s.events.classes_changed.emit()

    def do(self, s: "Session") -> None:
        row = s.store.conn.execute("SELECT color, dynamic FROM classes WHERE id=?", (self.class_id,)).fetchone()
        if row is None:
            from ..errors import NotFound
            raise NotFound(f"no class {self.class_id}")
        self._before = row
        self._set(s, self.color if self.color is not None else row[0],
                  int(self.dynamic) if self.dynamic is not None else row[1])

    def undo(self, s: "Session") -> None:
        self._set(s, *self._before)


@dataclass
class DeleteClass(Command):
    """Remove a class and every label of it; undo restores both exactly."""

    class_id: int
    _row: tuple | None = field(default=None, repr=False)
    _labels: list = field(default_factory=list, repr=False)
    _frames: set = field(default_factory=set, repr=False)
    text: str = "delete class"

    def do(self, s: "Session") -> None:
        with s.store.transaction() as c:
            self._row = c.execute("SELECT id, name, color, ord, dynamic FROM classes WHERE id=?",
                                  (self.class_id,)).fetchone()
            if self._row is None:
                from ..errors import NotFound
                raise NotFound(f"no class {self.class_id}")
            self._labels = c.execute("SELECT * FROM segment_labels WHERE class_id=?", (self.class_id,)).fetchall()
            self._frames = {r[0] for r in c.execute(
                "SELECT DISTINCT s.frame_idx FROM segment_labels l JOIN segments s ON s.id=l.segment_id "
                "WHERE l.class_id=?", (self.class_id,))}
            c.execute("DELETE FROM segment_labels WHERE class_id=?", (self.class_id,))
            c.execute("DELETE FROM classes WHERE id=?", (self.class_id,))
            s.store.log_event("delete_class", {"id": self.class_id, "name": self._row[1], "labels": len(self._labels)})
        self._emit(s)

    def undo(self, s: "Session") -> None:
        with s.store.transaction() as c:
            c.execute("INSERT INTO classes(id, name, color, ord, dynamic) VALUES (?,?,?,?,?)", self._row)
            if self._labels:
                c.executemany("INSERT INTO segment_labels VALUES (?,?,?,?,?)", self._labels)
            s.store.log_event("undelete_class", {"id": self.class_id})
        self._emit(s)

    def _emit(self, s: "Session") -> None:
        s.events.classes_changed.emit()
        for f in sorted(self._frames):
            s.events.segment_labels_changed.emit(f)


@dataclass
class LabelSegments(Command):
    """Give segments a class (or None to clear), with its provenance (LabelSource)."""

    segment_ids: list[int]
    class_id: int | None
    source: LabelSource = LabelSource.OPERATOR
    confidence: float | None = None
    _before: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        self.source = LabelSource.parse(self.source)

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
                              (sid, self.class_id, self.source.value, self.confidence, now_ns()))
            s.store.log_event("label_segments", {"ids": self.segment_ids, "class_id": self.class_id,
                                                 "source": self.source.value})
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
    source: LabelSource = LabelSource.OPERATOR
    _before: tuple | None = field(default=None, repr=False)
    text: str = "label frame"

    def __post_init__(self) -> None:
        self.source = LabelSource.parse(self.source)

    def _write(self, c, value, source) -> None:
        c.execute("DELETE FROM frame_labels WHERE frame_idx=?", (self.frame_idx,))
        if value is not None:
            c.execute("INSERT INTO frame_labels VALUES (?,?,?,?)", (self.frame_idx, int(value), LabelSource(source).value,
                                                                    now_ns()))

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


@dataclass
class ProposeFrame(Command):
    """The queue handed this frame to the operator (status 'proposed' until resolved)."""

    frame_idx: int
    t_ns: int
    score: float | None
    policy: str
    proposal_id: int | None = None
    text: str = "propose frame"

    def do(self, s: "Session") -> None:
        with s.store.transaction() as c:
            self.proposal_id = c.execute(
                "INSERT INTO proposals(id, frame_idx, t_proposed, score, policy, status) VALUES (?,?,?,?,?,?)",
                (self.proposal_id, self.frame_idx, self.t_ns, self.score, self.policy, "proposed")).lastrowid
            s.store.log_event("propose", {"frame": self.frame_idx, "policy": self.policy})
        s.events.proposals_changed.emit()

    def undo(self, s: "Session") -> None:
        with s.store.transaction() as c:
            c.execute("DELETE FROM proposals WHERE id=?", (self.proposal_id,))
            s.store.log_event("unpropose", {"frame": self.frame_idx})
        s.events.proposals_changed.emit()


@dataclass
class ResolveProposal(Command):
    """A proposed frame was annotated or skipped."""

    frame_idx: int
    status: str                      # annotated | skipped (by the operator) | rejected (no features found)
    _ids: list = field(default_factory=list, repr=False)
    text: str = "resolve proposal"

    def __post_init__(self) -> None:
        if self.status not in ("annotated", "skipped", "rejected"):
            raise ValueError(f"proposal status {self.status!r}")

    def do(self, s: "Session") -> None:
        with s.store.transaction() as c:
            self._ids = [r[0] for r in c.execute("SELECT id FROM proposals WHERE frame_idx=? AND status='proposed'",
                                                 (self.frame_idx,))]
            c.executemany("UPDATE proposals SET status=? WHERE id=?", [(self.status, i) for i in self._ids])
            s.store.log_event("resolve_proposal", {"frame": self.frame_idx, "status": self.status})
        s.events.proposals_changed.emit()

    def undo(self, s: "Session") -> None:
        with s.store.transaction() as c:
            c.executemany("UPDATE proposals SET status='proposed' WHERE id=?", [(i,) for i in self._ids])
        s.events.proposals_changed.emit()


@dataclass
class SetRangeScale(Command):
    """Give the frames their true range: every range axis (and what is measured in metres along it:
    clicked features, segment positions) scaled by `factor`. For fan-image imports whose range was
    assumed; undo scales back."""

    factor: float
    _was_assumed: bool = field(default=False, repr=False)
    text: str = "set range"

    def __post_init__(self) -> None:
        if not (self.factor > 0 and self.factor != float("inf")):
            from ..errors import InputError
            raise InputError(f"range scale {self.factor!r} must be a positive number")

    def _scale(self, s: "Session", k: float, assumed: bool) -> None:
        import json

        import numpy as np
        with s.store.transaction() as c:
            for gid, r in c.execute("SELECT id, ranges FROM geometries").fetchall():
                c.execute("UPDATE geometries SET ranges=? WHERE id=?", ((np.frombuffer(r, np.float64) * k).tobytes(), gid))
            c.execute("UPDATE features SET r = r * ?", (k,))
            for sid, feats in c.execute("SELECT id, features FROM segments").fetchall():
                d = json.loads(feats)
                if "range" in d:
                    d["range"] *= k
                    c.execute("UPDATE segments SET features=? WHERE id=?", (json.dumps(d), sid))
            imp = s.store.get_json("import", {}) or {}
            imp["range_assumed"] = assumed
            c.execute("INSERT OR REPLACE INTO meta(key, value) VALUES ('import', ?)", (json.dumps(imp),))
            spec = s.frames.spec
            from dataclasses import replace
            s.frames.set_sonar(replace(spec, max_range=spec.max_range * k, min_range=spec.min_range * k), s.mounting)
            s.store.log_event("range_scale", {"factor": k})
        s.frames.reload()
        s.events.frames_appended.emit(len(s.frames))
        s.events.segments_changed.emit(-1)
        s.events.features_changed.emit(-1)

    def do(self, s: "Session") -> None:
        self._was_assumed = s.range_assumed
        self._scale(s, self.factor, False)

    def undo(self, s: "Session") -> None:
        self._scale(s, 1.0 / self.factor, self._was_assumed)


RECON_FORMAT = 1          # the JSON layout of a stored reconstruction (inputs + result); bump on change


@dataclass
class StoreReconstruction(Command):
    """Keep a reconstruction: its inputs (frames, clicks, poses, parameters) and outputs (landmarks,
    covariances, poses, timing). One row, one transaction: a kill mid-way stores nothing of it."""

    inputs: dict
    result: dict
    recon_id: int | None = None
    text: str = "reconstruct"

    def do(self, s: "Session") -> None:
        import json
        with s.store.transaction() as c:
            self.recon_id = c.execute("INSERT INTO reconstructions(id, created, params, result) VALUES (?,?,?,?)",
                                      (self.recon_id, now_ns(), json.dumps({"format": RECON_FORMAT, **self.inputs}),
                                       json.dumps({"format": RECON_FORMAT, **self.result}))).lastrowid
            s.store.log_event("reconstruction", {"id": self.recon_id, "landmarks": len(self.result.get("landmarks", {}))})
        s.events.reconstructions_changed.emit()

    def undo(self, s: "Session") -> None:
        with s.store.transaction() as c:
            c.execute("DELETE FROM reconstructions WHERE id=?", (self.recon_id,))
            s.store.log_event("reconstruction_undo", {"id": self.recon_id})
        s.events.reconstructions_changed.emit()
