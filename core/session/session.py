"""The one Session every panel shares: the single source of truth of the workstation.

Views subscribe to `session.events` (typed psygnal signals) and never poll; all operator edits
go through `session.commands` (undoable, committed on the spot). Heavy results (segments,
scores, models) are written by core pipelines through the methods here, which also emit.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from psygnal import Signal, SignalGroup

from ..sonar.frame import Mounting, PolarFrame, SonarSpec
from ..sonar.nav import NavTrack, Pose
from .commands import CommandStack
from .frames import FrameStore
from .operator_commands import AddClass
from .provenance import LabelSource, WeightsId
from .field_maps import FieldMapsMixin
from .live_recording import LiveRecordingMixin
from .marks import MarksMixin
from .results import ResultsMixin
from .store import SessionError, SessionStore, now_ns

# (name, colour, dynamic): the marina vocabulary of the segmentation paper. Colours from a palette made
# to be told apart (Okabe-Ito, colour-blind safe), none of them the grey of unlabelled segments.
DEFAULT_CLASSES = [
    ("pole", "#009e73", False), ("boat hull", "#d55e00", True), ("stone", "#56b4e9", False),
    ("fish", "#f0e442", True), ("swimmer", "#cc79a7", True), ("wharf", "#e69f00", False),
]


class SessionEvents(SignalGroup):
    """Everything a view may want to follow. Arguments are frame indices where one applies."""

    current_frame = Signal(int)
    frames_appended = Signal(int)          # new frame count
    nav_changed = Signal()
    classes_changed = Signal()
    segments_changed = Signal(int)         # frame (-1: many)
    segment_labels_changed = Signal(int)
    frame_labels_changed = Signal(int)
    scores_changed = Signal(str)           # model name
    proposals_changed = Signal()
    features_changed = Signal(int)
    models_changed = Signal()
    reconstructions_changed = Signal()
    cad_changed = Signal()
    field_maps_changed = Signal()         # a mapping run stored or undone
    ground_truth_changed = Signal()
    insonification_changed = Signal()
    semantic_map_changed = Signal()
    marks_changed = Signal()               # the pilot's target marks
    live_map_changed = Signal()            # session.live_map: objects named on the live view (not stored)


@dataclass(frozen=True)
class ClassDef:
    id: int
    name: str
    color: str
    dynamic: bool = False        # moving objects: sightings tracked, never merged into map objects


class Session(ResultsMixin, FieldMapsMixin, LiveRecordingMixin, MarksMixin):
    """A session file opened for work."""

    def __init__(self, store: SessionStore):
        self.store = store
        self.events = SessionEvents()
        self.commands = CommandStack(self)
        self.frames = FrameStore(store)
        self._nav: NavTrack | None = None
        self._poses: dict[tuple[int, int], tuple[NavTrack, Pose]] = {}    # (frame, t_ns) -> (track, its pose)
        self._current = 0
        self.live_map: dict = {"static": [], "dynamic": []}   # a view of the live overlay, never written

    # --- lifecycle ------------------------------------------------------------------
    @classmethod
    def create(cls, path: str | os.PathLike, spec: SonarSpec | None = None, mounting: Mounting | None = None,
               name: str | None = None, classes=DEFAULT_CLASSES) -> "Session":
        s = cls(SessionStore.create(path, name=name))
        s.frames.set_sonar(spec or SonarSpec(), mounting or Mounting())
        with s.store.transaction():
            for n, col, *dyn in classes:
                AddClass(n, col, dynamic=bool(dyn and dyn[0])).do(s)
        return s

    @classmethod
    def open(cls, path: str | os.PathLike, check: bool = True) -> "Session":
        return cls(SessionStore.open(path, check=check))

    def close(self) -> None:
        self.store.close()

    def atomic(self):
        """`with session.atomic():` — the session methods called inside commit together or not at all
        (an import, a simulated batch of frames with their truth)."""
        return self.store.transaction()

    def set_max_range(self, metres: float) -> None:
        """The operator gives the true maximum range (an undoable SetRangeScale)."""
        from .operator_commands import SetRangeScale
        if not metres > 0:
            from ..errors import InputError
            raise InputError(f"maximum range {metres!r} m must be positive")
        self.commands.push(SetRangeScale(float(metres) / float(self.frames[0].ranges[-1])))

    def save_copy(self, dest: str | os.PathLike) -> Path:
        """File > Save a copy: one complete, consistent file (SQLite's backup API), safe while this
        session or another process writes to it."""
        dest = Path(dest)
        if dest.resolve() == self.path.resolve():
            raise SessionError(dest, "is the open session itself; choose another file")
        return self.store.backup_to(dest)

    def __enter__(self) -> "Session":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def path(self) -> Path:
        return self.store.path

    @property
    def name(self) -> str:
        return self.store.get_meta("name", self.path.stem) or self.path.stem

    @property
    def range_assumed(self) -> bool:
        """True when the ranges are not known (a fan-image import without the sonar's range)."""
        return bool((self.store.get_json("import", {}) or {}).get("range_assumed", False))

    @property
    def has_clock(self) -> bool:
        """False when the source carried no time (a folder of fan images): times are frame order only."""
        return bool((self.store.get_json("import", {}) or {}).get("clock", True))

    @property
    def spec(self) -> SonarSpec:
        return self.frames.spec

    @property
    def mounting(self) -> Mounting:
        return self.frames.mounting

    # --- frames and time ----------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.frames)

    @property
    def current_index(self) -> int:
        return self._current

    @current_index.setter
    def current_index(self, idx: int) -> None:
        n = len(self.frames)
        idx = int(np.clip(idx, 0, max(n - 1, 0)))
        if idx != self._current:
            self._current = idx
            self.events.current_frame.emit(idx)

    def current_frame(self) -> PolarFrame | None:
        return self.frames[self._current] if len(self.frames) else None

    def append_frames(self, frames, **kw) -> int:
        n = self.frames.append(frames, **kw)
        self.events.frames_appended.emit(n)
        return n

    # --- navigation ----------------------------------------------------------------
    @property
    def nav(self) -> NavTrack:
        if self._nav is None:
            rows = self.store.reader().execute("SELECT t_ns, x, y, z, roll, pitch, yaw, cov FROM nav ORDER BY t_ns").fetchall()
            if not rows:
                self._nav = NavTrack.empty()
            else:
                a = np.array([r[:7] for r in rows], dtype=np.float64)
                covs = [r[7] for r in rows]
                cov = None
                if all(c is not None for c in covs):
                    cov = np.stack([np.frombuffer(c, np.float64).reshape(6, 6) for c in covs])
                self._nav = NavTrack(np.array([r[0] for r in rows], np.int64), a[:, 1:4], a[:, 4:7], cov)
        return self._nav

    def set_nav(self, track: NavTrack, table: str = "nav") -> None:
        """Replace navigation (table='nav') or the simulator's true trajectory (table='nav_truth')."""
        with self.store.transaction() as c:
            c.execute(f"DELETE FROM {table}")
            if table == "nav":
                cov = track.cov
                c.executemany("INSERT INTO nav VALUES (?,?,?,?,?,?,?,?)", [
                    (int(t), *map(float, p), *map(float, r), None if cov is None else cov[i].tobytes())
                    for i, (t, p, r) in enumerate(zip(track.t_ns, track.xyz, track.rpy))])
            else:
                c.executemany(f"INSERT INTO {table} VALUES (?,?,?,?,?,?,?)", [
                    (int(t), *map(float, p), *map(float, r)) for t, p, r in zip(track.t_ns, track.xyz, track.rpy)])
        if table == "nav":
            self._nav = None
            self.events.nav_changed.emit()

    def nav_truth(self) -> NavTrack:
        rows = self.store.reader().execute("SELECT * FROM nav_truth ORDER BY t_ns").fetchall()
        if not rows:
            return NavTrack.empty()
        a = np.array(rows, dtype=np.float64)
        return NavTrack(a[:, 0].astype(np.int64), a[:, 1:4], a[:, 4:7])

    def pose_of_frame(self, idx: int) -> Pose | None:
        """The vehicle's pose at a frame's time; the views of one shown ping (HUD, info, overlays) share it."""
        nav = self.nav
        if len(nav) == 0:
            return None
        t = int(self.frames.timestamps[idx])
        hit = self._poses.get((idx, t))
        if hit is not None and hit[0] is nav:          # the track grows in a live dive: a new track, a new pose
            return hit[1]
        pose = nav.pose_at(t)
        if len(self._poses) > 256:
            self._poses.clear()
        self._poses[(idx, t)] = (nav, pose)
        return pose

    # --- class vocabulary -------------------------------------------------------------
    def classes(self) -> list[ClassDef]:
        rows = self.store.reader().execute("SELECT id, name, color, dynamic FROM classes ORDER BY ord, id").fetchall()
        return [ClassDef(r[0], r[1], r[2], bool(r[3])) for r in rows]

    def class_by_name(self, name: str) -> ClassDef | None:
        return next((c for c in self.classes() if c.name == name), None)

    # --- labels and results (read side) -------------------------------------------------
    def frame_labels(self) -> dict[int, bool]:
        return {int(f): bool(v) for f, v in self.store.reader().execute("SELECT frame_idx, informative FROM frame_labels")}

    def segment_labels(self, frame_idx: int | None = None) -> dict[int, tuple[int, LabelSource, float | None]]:
        q = ("SELECT l.segment_id, l.class_id, l.source, l.confidence FROM segment_labels l"
             " JOIN segments s ON s.id = l.segment_id")
        args: tuple = ()
        if frame_idx is not None:
            q += " WHERE s.frame_idx=?"
            args = (frame_idx,)
        return {r[0]: (r[1], LabelSource(r[2]), r[3]) for r in self.store.reader().execute(q, args)}

    def features(self, frame_idx: int) -> list[tuple[int | None, float, float]]:
        return [tuple(r) for r in self.store.reader().execute(
            "SELECT feature_id, r, theta FROM features WHERE frame_idx=? ORDER BY id", (frame_idx,))]

    def annotation_ms(self, frame_idx: int) -> float | None:
        """How long the operator took to click this frame's features."""
        row = self.store.reader().execute("SELECT annotate_ms FROM features WHERE frame_idx=? LIMIT 1",
                                          (frame_idx,)).fetchone()
        return None if row is None else row[0]

    def annotated_frames(self) -> list[int]:
        return [r[0] for r in self.store.reader().execute("SELECT DISTINCT frame_idx FROM features ORDER BY frame_idx")]

    # --- summary ----------------------------------------------------------------------
    def summary(self) -> dict:
        """What `sonardesk info` prints."""
        t = self.frames.timestamps
        st = self.store
        nav = self.nav
        label_counts: dict[str, int] = {}
        for name, n in st.reader().execute(
                "SELECT c.name, COUNT(*) FROM segment_labels l JOIN classes c ON c.id = l.class_id GROUP BY c.name"):
            label_counts[name] = n
        fl = dict(st.reader().execute("SELECT informative, COUNT(*) FROM frame_labels GROUP BY informative").fetchall())
        return {
            "path": str(self.path),
            "name": self.name,
            "schema_version": st.schema_version,
            "frames": int(t.size),
            "start_ns": int(t[0]) if t.size else None,
            "duration_s": float((t[-1] - t[0]) * 1e-9) if t.size > 1 else 0.0,
            "sonar": self.spec.to_dict(),
            "mounting": self.mounting.to_dict(),
            "nav": {"samples": len(nav), "span_s": float((nav.span_ns[1] - nav.span_ns[0]) * 1e-9) if len(nav) else 0.0},
            "classes": [c.name for c in self.classes()],
            "segments": st.count("segments"),
            "segment_labels": label_counts,
            "frame_labels": {"informative": fl.get(1, 0), "not_informative": fl.get(0, 0)},
            "features": st.count("features"),
            "annotated_frames": len(self.annotated_frames()),
            "scored_frames": st.count("scores"),
            "proposals": st.count("proposals"),
            "models": st.count("models"),
            "ground_truth_frames": st.count("gt_frames"),
            "sources": [dict(kind=k, uri=u) for k, u in st.reader().execute("SELECT kind, uri FROM sources")],
        }


__all__ = ["ClassDef", "LabelSource", "Session", "SessionError", "SessionEvents", "WeightsId", "now_ns"]
