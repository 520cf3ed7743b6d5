"""The peak rule against a learned segmenter on frames the network never saw: train on the earlier masked
frames (by index), test both on the later ones, object recall and segment precision per class
(recall.py's definitions), and the time per frame on one core.
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from ..errors import InputError
from ..session.session import Session
from .learned import LearnedSegmenter, SegmenterConfig
from .pipeline import params_for_session
from .recall import diagnose, summarise
from .segmenter import PeakSegmenter
from .segmenters import masked_frames, training_data


def class_names(session: Session) -> dict[int, str]:
    """Mask class id -> name, as the importer recorded it (ids as text where it recorded none)."""
    cm = session.store.get_json("class_map") or {}
    return {int(k): str(v) for k, v in cm.items() if int(k)}


def evaluate_segmenters(session: Session, test_fraction: float = 0.5, config: SegmenterConfig | None = None,
                        progress: Callable[[int, int], bool | None] | None = None, timing_frames: int = 50,
                        source: str = "masks") -> dict:
    """Train a learned segmenter on the earlier (1 - test_fraction) masked frames; both segmenters on the rest.
    source "labels": the network learns from masks made of the segments labelled on the earlier frames
    (segmenters.label_mask) instead of their object masks; it is scored against the masks all the same."""
    frames = masked_frames(session)
    if len(frames) < 4:
        raise InputError(f"{session.path}: comparing segmenters needs at least 4 frames with object masks (found {len(frames)})")
    cut = int(round(len(frames) * (1 - test_fraction)))
    if not 2 <= cut < len(frames):
        raise InputError(f"--held-out {test_fraction}: leaves no frames on one side of {len(frames)}")
    train, test = frames[:cut], frames[cut:]
    images, masks = training_data(session, frames)
    taught = masks[:cut] if source == "masks" else training_data(session, train, source)[1]
    model = LearnedSegmenter.train(images[:cut], taught, train, config, progress)
    names = class_names(session)
    params = params_for_session(session)
    rule = PeakSegmenter(params)
    out = {"train_frames": [train[0], train[-1]], "test_frames": [test[0], test[-1]], "n_train": len(train), "n_test": len(test),
           "taught_from": source,
           "learned": {"threshold": model.threshold, "min_px": model.min_px, "width": model.config.width,
                       "epochs": model.config.epochs, "validation": model.history[-1] if model.history else None}}
    peak_ms, net_ms, r_peak, r_net = [], [], [], []
    for k, (im, m) in enumerate(zip(images[cut:], masks[cut:])):
        t = time.perf_counter()
        sp = rule(im)
        peak_ms.append((time.perf_counter() - t) * 1e3)
        t = time.perf_counter()
        sn = model(im)
        net_ms.append((time.perf_counter() - t) * 1e3)
        r_peak.append(diagnose(im, m, params, segments=sp))
        r_net.append(diagnose(im, m, None, segments=sn))
    out["peak_rule"] = {"params": params.to_dict(), **summarise(r_peak, names)}
    out["learned"].update(summarise(r_net, names))
    out["time_ms"] = {"peak_rule": round(float(np.median(peak_ms[:timing_frames])), 2),
                      "learned": round(float(np.median(net_ms[:timing_frames])), 2),
                      "note": "median per frame, in this process's torch threads"}
    out["model"] = model
    return out
