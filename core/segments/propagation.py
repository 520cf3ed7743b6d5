"""Label propagation: a label given once follows the same object into the next frames, by overlap in the
polar image and agreement of world positions (navigation + mounting), for the operator to confirm.

Labels come from the nearest labelled frame behind the operator (in the direction they move, up to
max_gap frames back), so skipping a frame or two while stepping, or a playback stop a few pings on,
still carries them; across gaps the world positions carry the match where the pixels no longer overlap."""

from __future__ import annotations

import numpy as np

from ..session.session import Session
from ..sonar.geometry import polar_to_sonar, sonar_to_world
from .pipeline import StoredSegment, ensure_frame_segments, frame_segments


def _world_xy(session: Session, idx: int, seg: StoredSegment) -> np.ndarray | None:
    pose = session.pose_of_frame(idx)
    if pose is None:
        return None
    p = polar_to_sonar(seg.features["range"], seg.features["bearing"], 0.0)
    return sonar_to_world(p, pose, session.mounting)[:2]


def _overlap(a: StoredSegment, b: StoredSegment) -> float:
    ab, am = a.pixels()
    bb, bm = b.pixels()
    A = set(zip(ab.tolist(), am.tolist()))
    B = set(zip(bb.tolist(), bm.tolist()))
    return len(A & B) / max(min(len(A), len(B)), 1)


def propagate(session: Session, src: int, dst: int, max_dist_m: float = 1.0, min_overlap: float = 0.2):
    """[(dst segment id, class id, score)] for labelled segments of frame src matched in frame dst."""
    labels = session.segment_labels(src)
    if not labels:
        return []
    src_segs = {s.id: s for s in frame_segments(session, src)}
    dst_segs = ensure_frame_segments(session, dst)
    taken = session.segment_labels(dst)
    out = []
    for sid, (cid, source, _) in labels.items():
        a = src_segs.get(sid)
        if a is None or not source.is_training:        # unconfirmed labels never seed more labels
            continue
        wa = _world_xy(session, src, a)
        best, best_score = None, 0.0
        for b in dst_segs:
            if b.id in taken:
                continue
            ov = _overlap(a, b)
            d = None
            if wa is not None:
                wb = _world_xy(session, dst, b)
                d = float(np.linalg.norm(wa - wb))
            score = ov if d is None else ov * 0.5 + 0.5 * max(0.0, 1 - d / max_dist_m)
            if (ov >= min_overlap or (d is not None and d < max_dist_m)) and score > best_score:
                best, best_score = b, score
        if best is not None:
            out.append((best.id, cid, round(best_score, 3)))
    return out


def nearest_labelled_frame(session: Session, idx: int, direction: int, max_gap: int = 5) -> int | None:
    """The closest frame to idx, on the side it was reached from (direction +1: coming from lower
    indices), within max_gap frames, that holds labels to propagate."""
    if direction == 0:
        return None
    lo, hi = (idx - max_gap, idx - 1) if direction > 0 else (idx + 1, idx + max_gap)
    frames = session.labelled_frames_between(lo, hi)
    if not frames:
        return None
    return min(frames, key=lambda f: abs(f - idx))
