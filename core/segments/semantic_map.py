"""The semantic map: classified segments placed in the world (pose + mounting, elevation taken as 0),
static classes merged across frames into map objects, dynamic ones kept as tracks of sightings."""

from __future__ import annotations

import json
from collections import deque

import numpy as np

from ..session.session import Session
from ..sonar.geometry import polar_to_sonar, sonar_to_world
from .naming import name_session_segments



def dynamic_classes(session: Session) -> set[str]:
    """Names of the session's moving classes (ClassDef.dynamic, edited in the Segments panel); any other
    name, a class the session does not know included, is placed as a static object."""
    return {c.name for c in session.classes() if c.dynamic}


def place(session: Session, frame_idx: int, features: dict) -> list[float] | None:
    """World position of a segment (its mean range and bearing, elevation taken as 0); None without nav."""
    if len(session.nav) == 0:
        return None
    pose = session.pose_of_frame(frame_idx)
    return sonar_to_world(polar_to_sonar(features["range"], features["bearing"], 0.0), pose, session.mounting).tolist()


def merge_static(static: list[dict], s: dict, merge_m: float) -> None:
    """Fold one static sighting into the map objects: the same class within merge_m is the same object."""
    for m in static:
        if m["class"] == s["class"] and np.linalg.norm(np.subtract(m["xyz"][:2], s["xyz"][:2])) < merge_m:
            n = m["sightings"]
            m["xyz"] = ((np.array(m["xyz"]) * n + np.array(s["xyz"])) / (n + 1)).tolist()
            m["sightings"] = n + 1
            m["confidence"] = max(m["confidence"], s["confidence"])
            return
    static.append({"class": s["class"], "xyz": s["xyz"], "sightings": 1, "confidence": s["confidence"]})


class LiveSemanticMap:
    """Objects named on the live view placed in the world as the dive plays: static classes merged into
    objects, the latest dynamic sightings kept. In memory only (session.live_map); the stored map is
    built from stored classifications (build_semantic_map)."""

    def __init__(self, merge_m: float = 1.0, keep_dynamic: int = 300):
        self.merge_m, self.keep_dynamic = merge_m, keep_dynamic
        self.static: list[dict] = []
        self.dynamic: list[dict] = []
        self.frames: set[int] = set()       # the frames placed lately (a result may come twice), bounded
        self._order: deque[int] = deque()

    def add(self, session: Session, frame_idx: int, segments, classes, confidence) -> int:
        """Place the named segments of one live result (each frame once); returns how many were placed."""
        if frame_idx in self.frames:
            return 0
        self.frames.add(frame_idx)
        self._order.append(frame_idx)
        if len(self._order) > 4096:            # an hour's dive is 72,000 pings: remember the recent ones
            self.frames.discard(self._order.popleft())
        n = 0
        moving = dynamic_classes(session)
        for g, c, p in zip(segments, classes, confidence):
            if c is None:
                continue
            xyz = place(session, frame_idx, g.features)
            if xyz is None:
                return 0
            s = {"class": str(c), "xyz": xyz, "frame": int(frame_idx), "confidence": float(p)}
            if s["class"] in moving:
                self.dynamic.append(s)
            else:
                merge_static(self.static, s, self.merge_m)
            n += 1
        del self.dynamic[:-self.keep_dynamic]
        return n

    def publish(self, session: Session) -> None:
        session.live_map = {"static": [dict(m) for m in self.static], "dynamic": list(self.dynamic)}
        session.events.live_map_changed.emit()


def build_semantic_map(session: Session, model, min_confidence: float = 0.5, merge_m: float = 1.0) -> dict:
    rows = session.all_segment_features()
    if not rows or len(session.nav) == 0:
        return {"static": [], "dynamic": []}
    feats = [json.loads(r[2]) for r in rows]
    labels = session.segment_labels()
    names = {c.id: c.name for c in session.classes()}
    pred, conf = name_session_segments(session, model, rows)
    sightings = []
    for (sid, fidx, _), f, c, p in zip(rows, feats, pred, conf):
        if sid in labels and labels[sid][1].is_training:
            c, p = names.get(labels[sid][0], c), 1.0
        if p < min_confidence:
            continue
        sightings.append({"class": str(c), "xyz": place(session, fidx, f), "frame": int(fidx), "confidence": float(p)})
    static: list[dict] = []
    moving = dynamic_classes(session)
    for s in sightings:
        if s["class"] not in moving:
            merge_static(static, s, merge_m)
    dynamic = [s for s in sightings if s["class"] in moving]
    result = {"static": static, "dynamic": dynamic}
    session.store.set_json("semantic_map", result)
    session.events.semantic_map_changed.emit()
    return result
