"""The segment pipeline on a session: enhancement, segmentation, description, storage, training, prediction.

Segments are results (recomputable); labels on them are operator work (undoable commands). A frame
whose segments carry labels is never re-segmented, so no label loses its segment.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass

import lz4.frame
import numpy as np

from ..session.session import Session
from .enhance import InsonificationPattern
from .features import describe_all, feature_matrix
from .params import PRESETS, SegmentationParams, params_for
from .naming import SVM_KIND
from .segmenter import Segment
from .segmenters import describe_choice, segmenter_for_session


@dataclass
class StoredSegment:
    id: int
    frame_idx: int
    bbox: tuple[int, int, int, int]
    mask: np.ndarray          # bool patch over bbox
    features: dict
    outline: np.ndarray | None = None     # (K, 2) rows/cols in the patch, when already known (outline.py)

    def pixels(self) -> tuple[np.ndarray, np.ndarray]:
        b, m = np.nonzero(self.mask)
        return b + self.bbox[0], m + self.bbox[2]

    def contains(self, bin_: int, beam: int) -> bool:
        b0, b1, m0, m1 = self.bbox
        return b0 <= bin_ < b1 and m0 <= beam < m1 and bool(self.mask[bin_ - b0, beam - m0])


def params_for_session(session: Session) -> SegmentationParams:
    saved = session.store.get_json("segmentation_params")
    if saved:
        return SegmentationParams.from_dict(saved)
    sc = session.store.get_json("scenario") or {}
    model = session.spec.model
    bits = 8 if len(session) and session.frames[0].intensity.dtype == np.uint8 else 16
    sim = PRESETS.get(f"{model} (simulated)")
    # a simulated preset made for 8-bit compressed samples does not rescale to 16-bit linear counts
    if sc.get("simulated") and sim is not None and sim.bit_depth == bits:
        model = f"{model} (simulated)"
    return params_for(model, bits)


def set_params(session: Session, params: SegmentationParams) -> None:
    session.store.set_json("segmentation_params", params.to_dict())


def pattern_for(session: Session, idx: int, estimate: bool = True, max_frames: int = 48) -> InsonificationPattern | None:
    gid = session.frames.geometry_id(idx)
    p = InsonificationPattern.load(session, gid)
    if p is None and estimate and len(session) >= 10:
        same = [i for i in np.linspace(0, len(session) - 1, min(len(session), max_frames)).astype(int)
                if session.frames.geometry_id(int(i)) == gid]
        p = InsonificationPattern.estimate((session.frames[int(i)] for i in same), max_frames)
        p.save(session, gid)
    return p


def segment_frame(session: Session, idx: int, params: SegmentationParams | None = None,
                  pattern: InsonificationPattern | None = None, segmenter=None) -> tuple[list[Segment], list[dict]]:
    """Segments and their descriptions for one frame (nothing stored): the instant preview. The session's
    segmenter unless one is given (or params, which mean the peak rule with them)."""
    f = session.frames[idx]
    img = pattern.apply(f.intensity) if pattern is not None else f.intensity
    segs = (segmenter or segmenter_for_session(session, params))(img)
    return segs, describe_all(f, segs)


def _pack(seg: Segment) -> tuple[str, bytes]:
    m = seg.mask_patch()
    return json.dumps(list(seg.bbox)), lz4.frame.compress(np.packbits(m).tobytes())


def _unpack(bbox: str, blob: bytes) -> tuple[tuple[int, int, int, int], np.ndarray]:
    b = tuple(json.loads(bbox))
    h, w = b[1] - b[0], b[3] - b[2]
    bits = np.unpackbits(np.frombuffer(lz4.frame.decompress(blob), np.uint8))[: h * w]
    return b, bits.reshape(h, w).astype(bool)


def frame_segments(session: Session, idx: int) -> list[StoredSegment]:
    rows = session.segment_records(idx)
    out = []
    for sid, bbox, mask, feats in rows:
        b, m = _unpack(bbox, mask)
        out.append(StoredSegment(sid, idx, b, m, json.loads(feats)))
    return out


def store_segments(session: Session, idx: int, segs: list[Segment], feats: list[dict], run_id: int = 1) -> list[int]:
    """Store a frame's segments (a frame whose segments carry labels keeps its segments)."""
    records = []
    for s, d in zip(segs, feats):
        bbox, blob = _pack(s)
        records.append((bbox, s.n_px, blob, json.dumps(d)))
    return session.replace_segments(idx, records, run_id)


def ensure_frame_segments(session: Session, idx: int, pattern: InsonificationPattern | None = None) -> list[StoredSegment]:
    segs = frame_segments(session, idx)
    if segs or session.is_segmented(idx):
        return segs
    s, d = segment_frame(session, idx, pattern=pattern if pattern is not None else pattern_for(session, idx))
    store_segments(session, idx, s, d)
    return frame_segments(session, idx)


def extract(session: Session, frames=None, params: SegmentationParams | None = None, progress=None) -> dict:
    """Segment every frame (or the given ones) and store segments + features."""
    frames = list(range(len(session))) if frames is None else list(frames)
    explicit = params is not None
    params = params or params_for_session(session)
    set_params(session, params)
    seg = segmenter_for_session(session, params if explicit else None)
    t0 = time.perf_counter()
    n = 0
    for k, i in enumerate(frames):
        s, d = segment_frame(session, i, pattern=pattern_for(session, i), segmenter=seg)
        n += len(store_segments(session, i, s, d))
        if progress is not None and progress(k + 1, len(frames)) is False:
            break
    return {"frames": len(frames), "segments": n, "seconds": round(time.perf_counter() - t0, 2),
            "params": params.to_dict(), "segmenter": "peak rule (paper)" if explicit else describe_choice(session)}


def labelled_training_set(session: Session, names: list[str]) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Features and classes of what the operator labelled, confirmed or accepted; propagated labels and
    suggestions that nobody confirmed are not training data."""
    rows = session.training_segments()
    feats = [json.loads(r[1]) for r in rows]
    return feature_matrix(feats, names), np.array([r[2] for r in rows]), [r[0] for r in rows]


def training_frames(session: Session) -> np.ndarray:
    """The frame of each training segment, in labelled_training_set's order (for group splits)."""
    return np.array([r[3] for r in session.training_segments()], np.int64)


_FITTED: dict[tuple, object] = {}      # (session file, model id, data hash) -> classifier (an SVM's fit is slow)


def save_model(session: Session, model, name: str, metrics: dict | None = None, learned_from=None) -> int:
    """Store a segment model (the SVM as its training data, the CNN as safetensors); it becomes the latest.
    learned_from: the CNN's NamerOrigin (which segments it learned from; namer_origin.py)."""
    from .naming import dump
    kind, blob = dump(model)
    if kind == SVM_KIND:
        h = json.loads(blob)["data_hash"]
        params = {"gamma": model.gamma, "C": model.C, "features": list(model.config.features), "metrics": metrics or {}}
    else:
        h = model.data_hash
        params = {"inputs": model.config.inputs, "features": list(model.config.features), "temperature": model.temperature,
                  "classes": model.classes, "metrics": metrics or {}}
        if learned_from is not None:
            params["learned_from"] = learned_from.to_dict()
    mid = session.add_model(kind, name, params, blob, h)
    _FITTED[(str(session.path), mid, h)] = model
    return mid


def latest_model(session: Session):
    """The session's newest segment classifier, of either kind. A stored SVM is its training data (JSON, no
    pickle) and is re-fitted on load; the fit is kept per model id, so a panel or worker pays it once."""
    from .naming import KINDS, load
    found = [m for m in (session.latest_model(k) for k in KINDS) if m is not None]
    if not found:
        return None
    m = max(found, key=lambda m: m.id)
    key = (str(session.path), m.id, m.data_hash)
    if key not in _FITTED:
        _FITTED[key] = load(m.kind, session.model_blob(m.id), f"{session.path} model {m.id}")
    return _FITTED[key]
