"""Objects named on the live view: each frame as it is shown (playback or a live sonar) is segmented,
described and classified away from the display, and the result is handed back for the overlay.

Nothing is stored: live results are a view. The frame the operator stops on is segmented into the
session as usual (pipeline.ensure_frame_segments), with the same parameters, so what is labelled is
what was shown. `start_live_classifier` runs it in a child process (core/live_process.py) that keeps
at most one frame in flight and the newest one waiting, so the overlay is never more than a frame
behind and never queues up lag.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..live.process import LiveProcess
from ..session.session import Session
from .enhance import InsonificationPattern
from .features import describe_all
from .naming import dump, load, name_segments
from .pipeline import StoredSegment, latest_model, params_for_session, pattern_for
from .segmenters import segmenter_for_session


@dataclass
class LiveSegments:
    frame_idx: int
    segments: list[StoredSegment]           # ids -1, -2, ... (not stored)
    classes: list[str | None]               # None: no model, or less sure than min_confidence
    confidence: np.ndarray
    compute_ms: float                       # wall time of the work
    cpu_ms: float = 0.0                     # of which the worker ran (the rest: waiting for a core)
    latency_ms: float = 0.0                 # from offered to done
    extra: dict = field(default_factory=dict)


LATEST = object()          # LiveClassifier's default model: the session's latest


class LiveClassifier:
    """Segment + describe + classify one frame of a session (model None: segments only, unnamed)."""

    def __init__(self, session: Session, model=LATEST, min_confidence: float = 0.0, estimate_pattern: bool = True):
        self.session = session
        self.params = params_for_session(session)
        self.segmenter = segmenter_for_session(session)
        self.model = latest_model(session) if model is LATEST else model
        self.min_confidence = min_confidence
        self.estimate_pattern = estimate_pattern      # False where another process owns writing the session
        self._patterns: dict[int, InsonificationPattern | None] = {}
        self.warnings: list[str] = []

    def _pattern(self, idx: int) -> InsonificationPattern | None:
        gid = self.session.frames.geometry_id(idx)
        if gid not in self._patterns:
            self._patterns[gid] = pattern_for(self.session, idx, estimate=self.estimate_pattern)
        return self._patterns[gid]

    def classify(self, idx: int) -> LiveSegments:
        t0, c0 = time.perf_counter(), time.thread_time()
        if idx >= len(self.session.frames):
            self.session.frames.sync()               # a live recording: the window's recorder appended it
        f = self.session.frames[idx]
        pattern = self._pattern(idx)
        img = pattern.apply(f.intensity) if pattern is not None else f.intensity
        segs = self.segmenter(img)
        shapes: list = []                       # (mask patch, outline) of each, made once by describe_all
        feats = describe_all(f, segs, shapes)
        stored = [StoredSegment(-(i + 1), idx, g.bbox, mask, d, c)
                  for i, (g, d, (mask, c)) in enumerate(zip(segs, feats, shapes))]
        classes: list[str | None] = [None] * len(stored)
        conf = np.zeros(len(stored))
        if self.model is not None and stored:
            pred, conf = name_segments(self.model, img, stored, feats)
            classes = [str(p) if c >= self.min_confidence else None for p, c in zip(pred, conf)]
        return LiveSegments(idx, stored, classes, np.asarray(conf, float), (time.perf_counter() - t0) * 1e3,
                            cpu_ms=(time.thread_time() - c0) * 1e3)

    __call__ = classify

    def control(self, key: str, value) -> None:
        """Settings from the display process: 'model' ((kind, bytes) as naming.dump gives, or None),
        'min_confidence'."""
        if key == "model":
            self.model = None if value is None else load(*value, f"{self.session.path} live model")
        elif key == "min_confidence":
            self.min_confidence = float(value)
        else:
            raise KeyError(key)


def open_live_classifier(path: str, model: tuple[str, bytes] | None, min_confidence: float, warm_frame: int) -> LiveClassifier:
    """The child process's worker: its own read connection to the session file and its own copy of the
    model ((kind, bytes), naming.dump)."""
    import cv2
    import torch
    cv2.setNumThreads(1)
    torch.set_num_threads(1)              # one core for the live work, the other for the display
    s = Session.open(path, check=False)        # the window has just opened (and checked) this file
    blob, model, warnings = model, None, []
    if blob:
        try:
            model = load(*blob, f"{path} live model")
        except Exception as e:        # segments still show, unnamed; the failure is said once, never a restart loop
            warnings.append(f"model unusable, segments shown unnamed: {type(e).__name__}: {e}")
    live = LiveClassifier(s, model=model, min_confidence=min_confidence, estimate_pattern=False)
    live.warnings = warnings
    if len(s):
        live.classify(min(max(warm_frame, 0), len(s) - 1))   # first calls import and cache: not on a live frame
    return live


def start_live_classifier(session: Session, model, min_confidence: float,
                          on_result: Callable[[LiveSegments], None], priority=None) -> LiveProcess:
    """A child process classifying the frames offered to it (offer(idx, idx)); results to on_result."""
    def done(idx: int, res: LiveSegments, lat: float) -> None:
        res.latency_ms = lat * 1e3
        on_result(res)
    return LiveProcess("sonardesk.core.segments.live:open_live_classifier",
                       (str(session.path), dump(model) if model is not None else None, float(min_confidence),
                        int(session.current_index)), done, name="live-segments", priority=priority)
