"""Which segmenter a session uses: the paper's peak rule (the default) or a learned segmenter stored in it.

A learned segmenter is stored like the classifiers (the models table, safetensors bytes); the choice is
a session setting, so the preview, extraction, the live overlay (its child process reads the same
setting from the file) and the CLI all segment the same way. Training frames are those with per-pixel
object masks in the session: imported masks (the watertank dataset's) or the simulator's truth.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..errors import InputError
from ..session.session import Session
from .learned import KIND, LearnedSegmenter, SegmenterConfig
from .params import SegmentationParams
from .segmenter import PeakSegmenter

CHOICES = ("peak", "learned")
_LOADED: dict[tuple, LearnedSegmenter] = {}     # (session file, model id) -> segmenter


def chosen(session: Session) -> dict:
    """{"kind": "peak"} or {"kind": "learned", "model_id": id}."""
    return session.store.get_json("segmenter") or {"kind": "peak"}


def choose(session: Session, kind: str, model_id: int | None = None) -> dict:
    """Use the peak rule, or a stored learned segmenter (default: the newest one)."""
    if kind not in CHOICES:
        raise InputError(f"{session.path}: segmenter must be one of {', '.join(CHOICES)} (got {kind!r})")
    choice: dict = {"kind": "peak"}
    if kind == "learned":
        if model_id is None:
            m = session.latest_model(KIND)
            if m is None:
                raise InputError(f"{session.path}: no learned segmenter stored; train one first (segments train-segmenter)")
            model_id = m.id
        elif model_id not in {m.id for m in session.models(KIND)}:
            raise InputError(f"{session.path}: no learned segmenter with id {model_id}")
        choice = {"kind": "learned", "model_id": int(model_id)}
    session.store.set_json("segmenter", choice)
    return choice


def stored_segmenter(session: Session, model_id: int) -> LearnedSegmenter:
    key = (str(session.path), int(model_id))
    if key not in _LOADED:
        _LOADED[key] = LearnedSegmenter.from_bytes(session.model_blob(model_id), f"{session.path} segmenter {model_id}")
    return _LOADED[key]


def segmenter_for_session(session: Session, params: SegmentationParams | None = None):
    """The session's segmenter, a callable polar frame -> segments. Explicit params mean the peak rule
    with them (the parameter preview)."""
    from .pipeline import params_for_session
    c = chosen(session)
    if params is None and c.get("kind") == "learned":
        return stored_segmenter(session, c["model_id"])
    return PeakSegmenter(params or params_for_session(session))


def describe_choice(session: Session) -> str:
    c = chosen(session)
    return f"learned segmenter {c['model_id']}" if c.get("kind") == "learned" else "peak rule (paper)"


def masked_frames(session: Session) -> list[int]:
    """Frames that carry a per-pixel object mask (the training data of a learned segmenter)."""
    from ..session.ground_truth import GroundTruth
    return [i for i in GroundTruth(session).masked_frames() if i < len(session)]


SOURCES = ("masks", "labels")


def labelled_frames(session: Session) -> list[int]:
    """Frames where a person decided at least one segment's class (LabelSource.is_training)."""
    return sorted(int(i) for i in session.labelled_frames_between(0, max(len(session) - 1, 0)))


def label_mask(session: Session, idx: int) -> np.ndarray:
    """An object mask made from the operator's labels: the pixels of the frame's segments that carry a
    label a person decided (any class) are objects, every other pixel background. Where the operator
    left an object's segment unlabelled it counts as background, so frames labelled throughout train best."""
    from ..session.provenance import LabelSource
    from .pipeline import frame_segments
    labels = session.segment_labels(idx)
    f = session.frames[int(idx)]
    mask = np.zeros(f.intensity.shape, np.uint8)
    for seg in frame_segments(session, idx):
        lab = labels.get(seg.id)
        if lab is not None and LabelSource(lab[1]).is_training:
            b, m = seg.pixels()
            mask[b, m] = 1
    return mask


def training_data(session: Session, frames, source: str = "masks") -> tuple[list[np.ndarray], list[np.ndarray]]:
    """(insonification-corrected frames, object masks) of the given frames; source "masks": the per-pixel
    masks the session holds (imported or the simulator's truth), "labels": made from the operator's
    segment labels (label_mask)."""
    from ..session.ground_truth import GroundTruth
    from .pipeline import pattern_for
    if source not in SOURCES:
        raise InputError(f"{session.path}: train the segmenter from masks or labels (got {source!r})")
    gt = GroundTruth(session)
    images, masks = [], []
    for i in frames:
        if source == "labels":
            masks.append(label_mask(session, int(i)))
        else:
            t = gt.frame(int(i))
            if t is None or t.get("mask") is None:
                raise InputError(f"{session.path}: frame {int(i)} has no object mask to train on")
            masks.append(t["mask"])
        p = pattern_for(session, int(i))
        f = session.frames[int(i)]
        images.append(p.apply(f.intensity) if p is not None else f.intensity.astype(np.float32))
    return images, masks


def train_segmenter(session: Session, frames=None, config: SegmenterConfig | None = None, store: bool = True,
                    progress: Callable[[int, int], bool | None] | None = None,
                    source: str = "masks") -> tuple[LearnedSegmenter, int | None]:
    """Train on the session's masked frames, or (source "labels") the frames whose segments the operator
    labelled, or the given ones; stored as the newest learned segmenter."""
    if frames is None:
        frames = labelled_frames(session) if source == "labels" else masked_frames(session)
    frames = [int(i) for i in frames]
    if len(frames) < 2:
        what = "labelled segments" if source == "labels" else "object masks"
        raise InputError(f"{session.path}: a learned segmenter needs at least 2 frames with {what} (found {len(frames)})")
    images, masks = training_data(session, frames, source)
    seg = LearnedSegmenter.train(images, masks, frames, config, progress)
    seg.trained_on["source"] = source
    mid = None
    if store:
        params = {"threshold": seg.threshold, "min_px": seg.min_px, "width": seg.config.width, "source": source,
                  "trained_on": seg.trained_on, "history": seg.history[-1:] if seg.history else []}
        mid = session.add_model(KIND, "learned segmenter", params, seg.to_bytes())
        _LOADED[(str(session.path), mid)] = seg
    return seg, mid
