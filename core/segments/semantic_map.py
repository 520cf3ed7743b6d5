"""The semantic map: classified segments placed in the world (pose + mounting, elevation taken as 0),
static classes merged across frames into map objects, dynamic ones kept as tracks of sightings."""

from __future__ import annotations

import json

import numpy as np

from ..session.session import Session
from ..sonar.geometry import polar_to_sonar, sonar_to_world
from .features import feature_matrix

STATIC = {"pole", "stone", "wharf", "structure", "pipeline"}
DYNAMIC = {"fish", "swimmer", "boat hull"}


def build_semantic_map(session: Session, model, min_confidence: float = 0.5, merge_m: float = 1.0) -> dict:
    rows = session.store.reader().execute("SELECT id, frame_idx, features FROM segments").fetchall()
    if not rows or len(session.nav) == 0:
        return {"static": [], "dynamic": []}
    feats = [json.loads(r[2]) for r in rows]
    labels = session.segment_labels()
    names = {c.id: c.name for c in session.classes()}
    pred, conf = model.predict_with_confidence(feature_matrix(feats, list(model.config.features)))
    sightings = []
    for (sid, fidx, _), f, c, p in zip(rows, feats, pred, conf):
        if sid in labels and labels[sid][1] != "suggested":
            c, p = names.get(labels[sid][0], c), 1.0
        if p < min_confidence:
            continue
        pose = session.pose_of_frame(fidx)
        w = sonar_to_world(polar_to_sonar(f["range"], f["bearing"], 0.0), pose, session.mounting)
        sightings.append({"class": str(c), "xyz": w.tolist(), "frame": int(fidx), "confidence": float(p)})
    static: list[dict] = []
    for s in sightings:
        if s["class"] not in STATIC:
            continue
        for m in static:
            if m["class"] == s["class"] and np.linalg.norm(np.subtract(m["xyz"][:2], s["xyz"][:2])) < merge_m:
                n = m["sightings"]
                m["xyz"] = ((np.array(m["xyz"]) * n + np.array(s["xyz"])) / (n + 1)).tolist()
                m["sightings"] = n + 1
                m["confidence"] = max(m["confidence"], s["confidence"])
                break
        else:
            static.append({"class": s["class"], "xyz": s["xyz"], "sightings": 1, "confidence": s["confidence"]})
    dynamic = [s for s in sightings if s["class"] not in STATIC]
    result = {"static": static, "dynamic": dynamic}
    session.store.set_json("semantic_map", result)
    session.events.semantic_map_changed.emit()
    return result
