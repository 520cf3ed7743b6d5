"""The session's results, read and written through methods (the schema stays private to core/session):
scores keyed by the weights that made them, stored models, insonification patterns, segments,
ground truth written by the simulator and importers, proposals."""

from __future__ import annotations

import json
from dataclasses import dataclass

import lz4.frame
import numpy as np

from .provenance import TRAINING_SOURCES, LabelSource, SegmentOrigin, WeightsId, sql_list
from .store import now_ns


@dataclass(frozen=True)
class StoredModel:
    id: int
    kind: str
    name: str
    created: int
    params: dict
    data_hash: str | None


@dataclass(frozen=True)
class Proposal:
    id: int
    frame_idx: int
    t_proposed: int
    score: float | None
    policy: str
    status: str          # proposed | annotated | skipped


class ResultsMixin:
    """Mixed into Session: every method here goes through self.store and emits the matching event."""

    # --- scores ------------------------------------------------------------------------------
    def _score_key(self, weights: "WeightsId | str") -> str:
        return weights.key if isinstance(weights, WeightsId) else str(weights)

    def scores(self, weights: "WeightsId | str") -> np.ndarray:
        """n_info per frame made by these weights (NaN where not scored)."""
        out = np.full(len(self.frames), np.nan)
        rows = self.store.reader().execute("SELECT frame_idx, n_info FROM scores WHERE model=?",
                                           (self._score_key(weights),)).fetchall()
        if rows:                                 # in numpy: a live dive asks for 72,000 of them an hour
            a = np.array(rows, dtype=np.float64)
            f = a[:, 0].astype(np.int64)
            ok = (f >= 0) & (f < out.size)
            out[f[ok]] = a[ok, 1]
        return out

    def frames_scored_at_least(self, weights: "WeightsId | str", threshold: float) -> np.ndarray:
        """The frames whose n_info by these weights is at least `threshold`, in order: one query, and Python
        only for the frames that pass (the timeline asks twice a second while a dive grows by 72,000 scores an hour)."""
        rows = self.store.reader().execute("SELECT frame_idx FROM scores WHERE model=? AND n_info>=? ORDER BY frame_idx",
                                           (self._score_key(weights), float(threshold))).fetchall()
        return np.array([r[0] for r in rows if 0 <= r[0] < len(self.frames)], dtype=np.int64)

    def score_of(self, weights: "WeightsId | str", frame_idx: int) -> float | None:
        """One frame's n_info by these weights, or None (one row read: for code that runs per shown ping)."""
        row = self.store.reader().execute("SELECT n_info FROM scores WHERE model=? AND frame_idx=?",
                                          (self._score_key(weights), int(frame_idx))).fetchone()
        return None if row is None else float(row[0])

    def set_scores(self, weights: WeightsId, frame_idx, n_info, notify: bool = True) -> None:
        """Store scores for exactly the frames given (a cancelled job passes only what it finished).
        notify=False: the caller, writing from a thread of its own, emits scores_changed where its
        subscribers live (the GUI thread)."""
        if not isinstance(weights, WeightsId):
            raise TypeError("scores are keyed by a WeightsId (name + hash of the weights), not a free string")
        frame_idx, n_info = np.asarray(frame_idx), np.asarray(n_info, np.float64)
        if frame_idx.shape != n_info.shape or not np.all(np.isfinite(n_info)):
            raise ValueError("scores must be finite, one per frame index")
        with self.store.transaction() as c:
            c.execute("INSERT OR IGNORE INTO score_models VALUES (?,?,?,?,?)",
                      (weights.key, weights.name, weights.sha256, weights.origin, now_ns()))
            c.executemany("INSERT OR REPLACE INTO scores VALUES (?,?,?)",
                          [(int(i), weights.key, float(v)) for i, v in zip(frame_idx, n_info)])
        if notify:
            self.events.scores_changed.emit(weights.key)

    def score_models(self) -> list[WeightsId]:
        """The weights that have scores in this session, oldest first."""
        rows = self.store.reader().execute("SELECT name, sha256, origin FROM score_models ORDER BY created, key")
        return [WeightsId(*r) for r in rows]

    def scored_count(self, weights: "WeightsId | str") -> int:
        return self.store.count("scores", "WHERE model=?", (self._score_key(weights),))

    # --- stored models (classifiers, network weights) ---------------------------------------------
    def add_model(self, kind: str, name: str, params: dict, blob: bytes, data_hash: str | None = None) -> int:
        with self.store.transaction() as c:
            mid = c.execute("INSERT INTO models(kind, name, created, params, data_hash, blob) VALUES (?,?,?,?,?,?)",
                            (kind, name, now_ns(), json.dumps(params), data_hash, blob)).lastrowid
        self.events.models_changed.emit()
        return int(mid)

    def models(self, kind: str) -> list[StoredModel]:
        rows = self.store.reader().execute(
            "SELECT id, kind, name, created, params, data_hash FROM models WHERE kind=? ORDER BY id", (kind,))
        return [StoredModel(r[0], r[1], r[2], r[3], json.loads(r[4]), r[5]) for r in rows]

    def model_blob(self, model_id: int) -> bytes:
        row = self.store.reader().execute("SELECT blob FROM models WHERE id=?", (model_id,)).fetchone()
        if row is None:
            from ..errors import NotFound
            raise NotFound(f"{self.path}: no stored model {model_id}")
        return bytes(row[0])

    def latest_model(self, kind: str) -> StoredModel | None:
        ms = self.models(kind)
        return ms[-1] if ms else None

    # --- insonification pattern --------------------------------------------------------------------
    def save_insonification(self, geom_id: int, n_frames: int, pattern: np.ndarray) -> None:
        p = np.ascontiguousarray(pattern, np.float32)
        with self.store.transaction() as c:
            c.execute("INSERT OR REPLACE INTO insonification VALUES (?,?,?,?,?)",
                      (geom_id, n_frames, "float32", f"{p.shape[0]},{p.shape[1]}", lz4.frame.compress(p.tobytes())))
        self.events.insonification_changed.emit()

    def insonification(self, geom_id: int) -> tuple[int, np.ndarray] | None:
        row = self.store.reader().execute("SELECT n_frames, shape, data FROM insonification WHERE geom_id=?",
                                          (geom_id,)).fetchone()
        if row is None:
            return None
        shape = tuple(int(x) for x in row[1].split(","))
        return int(row[0]), np.frombuffer(lz4.frame.decompress(row[2]), np.float32).reshape(shape).copy()

    # --- segments (results; labels on them are operator work) ------------------------------------------
    def segment_records(self, frame_idx: int) -> list[tuple[int, str, bytes, str]]:
        """(id, bbox JSON, packed mask, features JSON) of one frame's stored segments."""
        return self.store.reader().execute(
            "SELECT id, bbox, mask, features FROM segments WHERE frame_idx=? ORDER BY id", (frame_idx,)).fetchall()

    def drawn_segment_ids(self, frame_idx: int | None = None) -> list[int]:
        """The segments the operator outlined (SegmentOrigin.DRAWN), of one frame or of all."""
        q, args = "SELECT id FROM segments WHERE origin=?", [SegmentOrigin.DRAWN.value]
        if frame_idx is not None:
            q, args = q + " AND frame_idx=?", args + [frame_idx]
        return [r[0] for r in self.store.reader().execute(q + " ORDER BY id", args)]

    def segment_frame(self, segment_id: int) -> int | None:
        """The frame a stored segment lies on (None: no such segment)."""
        row = self.store.reader().execute("SELECT frame_idx FROM segments WHERE id=?", (int(segment_id),)).fetchone()
        return None if row is None else int(row[0])

    def all_segment_features(self) -> list[tuple[int, int, str]]:
        """(id, frame, features JSON) of every stored segment."""
        return self.store.reader().execute("SELECT id, frame_idx, features FROM segments ORDER BY id").fetchall()

    def replace_segments(self, frame_idx: int, records: list[tuple[str, int, bytes, str]], run_id: int = 1) -> list[int]:
        """Store (bbox JSON, n_px, packed mask, features JSON) as the frame's segments, unless some of its
        segments carry labels: then nothing changes (no label loses its segment) and the old ids return.
        Outlines the operator drew (SegmentOrigin.DRAWN) stay either way; the segmenter's are replaced."""
        with self.store.transaction() as c:
            labelled = c.execute("SELECT COUNT(*) FROM segment_labels l JOIN segments s ON s.id=l.segment_id "
                                 "WHERE s.frame_idx=?", (frame_idx,)).fetchone()[0]
            if labelled:
                return [r[0] for r in c.execute("SELECT id FROM segments WHERE frame_idx=? ORDER BY id", (frame_idx,))]
            c.execute("DELETE FROM segments WHERE frame_idx=? AND origin=?", (frame_idx, SegmentOrigin.SEGMENTER.value))
            ids = [c.execute("INSERT INTO segments(frame_idx, run_id, bbox, n_px, mask, features) VALUES (?,?,?,?,?,?)",
                             (frame_idx, run_id, bbox, n_px, blob, feats)).lastrowid
                   for bbox, n_px, blob, feats in records]
            c.execute("INSERT OR REPLACE INTO meta(key, value) VALUES (?, '1')", (f"segmented:{frame_idx}",))
        self.events.segments_changed.emit(frame_idx)
        return ids

    def is_segmented(self, frame_idx: int) -> bool:
        return self.store.get_meta(f"segmented:{frame_idx}") is not None

    def segment_count(self) -> int:
        return self.store.count("segments")

    def label_count(self) -> int:
        return self.store.count("segment_labels")

    def label_counts(self) -> dict[int, int]:
        """Labelled segments per class id."""
        return dict(self.store.reader().execute(
            "SELECT class_id, COUNT(*) FROM segment_labels GROUP BY class_id").fetchall())

    def training_segments(self) -> list[tuple[int, str, str, int]]:
        """(segment id, features JSON, class name, frame) of the labels that are training data (LabelSource.is_training)."""
        return self.store.reader().execute(
            "SELECT s.id, s.features, c.name, s.frame_idx FROM segment_labels l JOIN segments s ON s.id=l.segment_id "
            f"JOIN classes c ON c.id=l.class_id WHERE l.source IN ({sql_list(TRAINING_SOURCES)}) ORDER BY s.id").fetchall()

    def labelled_frames_between(self, lo: int, hi: int) -> list[int]:
        """Frames in [lo, hi] holding labels that may seed propagation (training sources only)."""
        return [r[0] for r in self.store.reader().execute(
            "SELECT DISTINCT s.frame_idx FROM segment_labels l JOIN segments s ON s.id=l.segment_id "
            f"WHERE s.frame_idx BETWEEN ? AND ? AND l.source IN ({sql_list(TRAINING_SOURCES)})", (lo, hi))]

    def import_label(self, segment_id: int, class_id: int) -> None:
        """A label read from a training-set file (LabelSource.IMPORTED); callers emit once per import."""
        with self.store.transaction() as c:
            c.execute("INSERT OR REPLACE INTO segment_labels VALUES (?,?,?,?,?)",
                      (segment_id, class_id, LabelSource.IMPORTED.value, None, now_ns()))

    def clear_unconfirmed_labels(self, frame_idx: int) -> int:
        """Drop a frame's labels that nobody confirmed (propagated, suggested): what an import may replace."""
        with self.store.transaction() as c:
            n = c.execute("DELETE FROM segment_labels WHERE segment_id IN (SELECT id FROM segments WHERE frame_idx=?) "
                          f"AND source NOT IN ({sql_list(TRAINING_SOURCES)})", (frame_idx,)).rowcount
        return n

    # --- ground truth (the simulator's, or an imported data set's) ------------------------------------
    def add_ground_truth(self, rows) -> None:
        """rows: (frame, pose JSON, informative or None, features JSON, objects JSON, lz4 int16 mask or None)."""
        with self.store.transaction() as c:
            c.executemany("INSERT OR REPLACE INTO gt_frames VALUES (?,?,?,?,?,?)", list(rows))
        self.events.ground_truth_changed.emit()

    def set_ground_truth_scene(self, key: str, value: bytes) -> None:
        with self.store.transaction() as c:
            c.execute("INSERT OR REPLACE INTO gt_scene VALUES (?, ?)", (key, value))
        self.events.ground_truth_changed.emit()

    # --- reconstructions (written by the StoreReconstruction command) ------------------------------------
    def reconstructions(self) -> list[tuple[int, int, dict, dict]]:
        """(id, created ns, inputs and parameters, result) of each stored reconstruction, oldest first."""
        return [(r[0], r[1], json.loads(r[2]), json.loads(r[3])) for r in self.store.reader().execute(
            "SELECT id, created, params, result FROM reconstructions ORDER BY id")]

    def latest_reconstruction(self) -> tuple[int, int, dict, dict] | None:
        rs = self.reconstructions()
        return rs[-1] if rs else None

    # --- proposals (written by the ProposeFrame / ResolveProposal commands) ----------------------------
    def proposals(self) -> list[Proposal]:
        return [Proposal(*r) for r in self.store.reader().execute(
            "SELECT id, frame_idx, t_proposed, score, policy, status FROM proposals ORDER BY id")]
