"""Naming segments with either kind of model, the paper's SVM on features or the learned CNN on patches:
one call for a frame's segments and one for a session's, whichever model the operator chose, and the
models as stored bytes (kind, blob) for the session and for the live classifier's child process.
"""

from __future__ import annotations

import json
from typing import Iterable, NamedTuple

import numpy as np

from ..errors import InputError
from ..session.session import Session
from .features import feature_matrix
from .namer_origin import CARRIED, LABELLED, NamerOrigin
from .patches import cut_patches

SVM_KIND = "segment-svm"
CNN_KIND = "segment-cnn"
KINDS = (SVM_KIND, CNN_KIND)
MODEL_CHOICES = {"svm": SVM_KIND, "cnn": CNN_KIND}


def kind_of(model) -> str:
    from .cnn import SegmentCNN
    return CNN_KIND if isinstance(model, SegmentCNN) else SVM_KIND


def dump(model) -> tuple[str, bytes]:
    """(kind, bytes) of a model: JSON data for the SVM, safetensors for the CNN."""
    if kind_of(model) == CNN_KIND:
        return CNN_KIND, model.to_bytes()
    return SVM_KIND, model.to_json().encode()


def load(kind: str, blob: bytes, where: str = "model"):
    if kind == CNN_KIND:
        from .cnn import SegmentCNN
        return SegmentCNN.from_bytes(blob, where)
    if kind == SVM_KIND:
        from .classifier import SegmentClassifier
        try:
            text = blob.decode("utf-8")
        except UnicodeDecodeError:
            raise InputError(f"{where}: not a SonarDesk model file (binary data)") from None
        return SegmentClassifier.from_json(text, where)
    raise InputError(f"{where}: unknown segment model kind {kind!r}")


def load_file(path) -> object:
    """A model file of either kind, told apart by its first bytes (safetensors starts with its header size)."""
    with open(path, "rb") as f:
        blob = f.read()
    kind = SVM_KIND if blob.lstrip()[:1] == b"{" else CNN_KIND
    return load(kind, blob, str(path))


def save_file(model, path) -> None:
    with open(path, "wb") as f:
        f.write(dump(model)[1])


def name_segments(model, image: np.ndarray | None, segments: Iterable, feats: list[dict]) -> tuple[np.ndarray, np.ndarray]:
    """Class and calibrated confidence of each segment. segments: objects with .bbox and a mask patch
    (.mask, or .mask_patch()); image: the enhanced polar frame (only the CNN looks at it)."""
    segments = list(segments)
    if not segments:
        return np.array([], str), np.zeros(0)
    X = feature_matrix(feats, list(model.config.features))
    if not getattr(model, "needs_image", False):
        return model.predict_with_confidence(X)
    if image is None:
        raise InputError("the segment CNN needs the frame's image")
    P, scale = cut_patches(image, ((g.bbox, _mask(g)) for g in segments), native=model.config.native)
    return model.predict_with_confidence(P, scale, X)


def _mask(g) -> np.ndarray:
    m = getattr(g, "mask", None)
    return m if isinstance(m, np.ndarray) else g.mask_patch()


def enhanced(session: Session, idx: int, patterns: dict | None = None) -> np.ndarray:
    """The frame as the segmenter saw it: insonification-corrected when the pattern is stored."""
    from .pipeline import pattern_for
    gid = session.frames.geometry_id(idx)
    if patterns is None or gid not in patterns:
        p = pattern_for(session, idx, estimate=False)
        if patterns is not None:
            patterns[gid] = p
    else:
        p = patterns[gid]
    f = session.frames[idx]
    return p.apply(f.intensity) if p is not None else f.intensity.astype(np.float32)


def name_session_segments(session: Session, model, rows) -> tuple[np.ndarray, np.ndarray]:
    """rows: session.all_segment_features() (segment id, frame, features JSON). The CNN reads each
    frame once and cuts its segments' patches."""
    feats = [json.loads(r[2]) for r in rows]
    if not getattr(model, "needs_image", False):
        return model.predict_with_confidence(feature_matrix(feats, list(model.config.features)))
    from .pipeline import frame_segments
    pred = np.empty(len(rows), object)
    conf = np.zeros(len(rows))
    by_frame: dict[int, list[int]] = {}
    for k, r in enumerate(rows):
        by_frame.setdefault(int(r[1]), []).append(k)
    patterns: dict = {}
    for fidx, ks in by_frame.items():
        segs = {g.id: g for g in frame_segments(session, fidx)}
        img = enhanced(session, fidx, patterns)
        p, c = name_segments(model, img, [segs[rows[k][0]] for k in ks], [feats[k] for k in ks])
        pred[ks], conf[ks] = p, c
    return pred.astype(str), conf


class CNNTrainingSet(NamedTuple):
    """What the CNN namer learns from, and which segments those were (stored with the model)."""
    patches: np.ndarray
    scales: np.ndarray
    features: np.ndarray
    classes: np.ndarray
    frames: np.ndarray
    origin: NamerOrigin


def cnn_training_set(session: Session, names: list[str], native: int = 0, carry: bool = True) -> CNNTrainingSet:
    """The operator's training labels as the CNN learns from them (native: CNNConfig.native's window).
    With a learned segmenter chosen (and carry), the classes carried to that segmenter's own segments of
    the labelled frames (carried_labels.py), so the namer learns from segments shaped as those it will
    name; else the labelled segments themselves."""
    from .pipeline import frame_segments
    from .segmenters import chosen, segmenter_for_session
    rows = session.training_segments()
    c = chosen(session)
    if carry and c.get("kind") == "learned":
        got = _carried_set(session, rows, names, native, segmenter_for_session(session))
        if got is not None:
            return CNNTrainingSet(*got, NamerOrigin(CARRIED, int(c["model_id"]), len(got[3])))
    by_frame: dict[int, list[int]] = {}
    for k, r in enumerate(rows):
        by_frame.setdefault(int(r[3]), []).append(k)
    from .patches import CONTEXT, patch_channels
    P = np.zeros((len(rows), patch_channels(native), CONTEXT, CONTEXT), np.float32)
    S = np.zeros((len(rows), 2), np.float32)
    patterns: dict = {}
    for fidx, ks in by_frame.items():
        segs = {g.id: g for g in frame_segments(session, fidx)}
        img = enhanced(session, fidx, patterns)
        P[ks], S[ks] = cut_patches(img, ((segs[rows[k][0]].bbox, segs[rows[k][0]].mask) for k in ks), native=native)
    X = feature_matrix([json.loads(r[1]) for r in rows], names)
    return CNNTrainingSet(P, S, X, np.array([r[2] for r in rows]), np.array([r[3] for r in rows], np.int64),
                          NamerOrigin(LABELLED, None, len(rows)))


def _carried_set(session: Session, rows: list, names: list[str], native: int, segmenter):
    """cnn_training_set's arrays from the segmenter's segments with the operator's classes carried (None
    where no segment carries a class)."""
    from .carried_labels import carried_segments
    from .features import describe_all
    P, S, F, y, fr = [], [], [], [], []
    patterns: dict = {}
    for fidx in sorted({int(r[3]) for r in rows}):
        img = enhanced(session, fidx, patterns)
        pairs = carried_segments(session, fidx, img, segmenter, rows)
        if pairs:
            p_, s_ = cut_patches(img, ((g.bbox, g.mask_patch()) for g, _ in pairs), native=native)
            P.append(p_)
            S.append(s_)
            F += describe_all(session.frames[fidx], [g for g, _ in pairs])
            y += [c for _, c in pairs]
            fr += [fidx] * len(pairs)
    if not y:
        return None
    return np.concatenate(P), np.concatenate(S), feature_matrix(F, names), np.array(y), np.array(fr, np.int64)
