"""Objects named on the live view: each frame as it is shown (playback or a live sonar) is segmented,
described and classified off the display thread, and the result is handed back for the overlay.

Nothing is stored: live results are a view. The frame the operator stops on is segmented into the
session as usual (pipeline.ensure_frame_segments), with the same parameters, so what is labelled is
what was shown. The worker keeps the newest frame when it falls behind (core/live.py), so the overlay
is never more than one frame old and never queues up lag.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..live import LiveWorker
from ..session.session import Session
from .enhance import InsonificationPattern
from .features import describe_all, feature_matrix
from .pipeline import StoredSegment, latest_model, params_for_session, pattern_for
from .segmenter import PeakSegmenter


@dataclass
class LiveSegments:
    frame_idx: int
    segments: list[StoredSegment]           # ids -1, -2, ... (not stored)
    classes: list[str | None]               # None: no model yet
    confidence: np.ndarray
    compute_ms: float                       # wall time of the work
    cpu_ms: float = 0.0                     # of which this thread ran (the rest: waiting for a core or the GIL)
    latency_ms: float = 0.0                 # from offered to done
    extra: dict = field(default_factory=dict)


class LiveClassifier:
    """Segment + describe + classify one frame of a session; `start()` runs it on a LiveWorker."""

    def __init__(self, session: Session, model=None, min_confidence: float = 0.0):
        self.session = session
        self.params = params_for_session(session)
        self.segmenter = PeakSegmenter(self.params)
        self.model = model if model is not None else latest_model(session)
        self.min_confidence = min_confidence
        self._patterns: dict[int, InsonificationPattern | None] = {}
        self.worker: LiveWorker | None = None
        self.warm: LiveSegments | None = None
        if len(session):                        # estimate (and store) on the calling thread, not the worker's,
            self._pattern(session.current_index, estimate=True)
            # and run once: first calls import and cache (sklearn, OpenCV) while holding the GIL, which
            # would stall the display for a frame or two at the start of playback
            self.warm = self.classify(session.current_index)

    def _pattern(self, idx: int, estimate: bool = False) -> InsonificationPattern | None:
        gid = self.session.frames.geometry_id(idx)
        if gid not in self._patterns or (self._patterns[gid] is None and estimate):
            self._patterns[gid] = pattern_for(self.session, idx, estimate=estimate)
        return self._patterns[gid]

    def classify(self, idx: int) -> LiveSegments:
        t0, c0 = time.perf_counter(), time.thread_time()
        f = self.session.frames[idx]
        pattern = self._pattern(idx)
        img = pattern.apply(f.intensity) if pattern is not None else f.intensity
        segs = self.segmenter(img)
        outlines: list = []
        feats = describe_all(f, segs, outlines)
        stored = [StoredSegment(-(i + 1), idx, g.bbox, g.mask_patch(), d, c)
                  for i, (g, d, c) in enumerate(zip(segs, feats, outlines))]
        classes: list[str | None] = [None] * len(stored)
        conf = np.zeros(len(stored))
        if self.model is not None and stored:
            X = feature_matrix(feats, list(self.model.config.features))
            pred, conf = self.model.predict_with_confidence(X)
            classes = [str(p) if c >= self.min_confidence else None for p, c in zip(pred, conf)]
        return LiveSegments(idx, stored, classes, np.asarray(conf, float), (time.perf_counter() - t0) * 1e3,
                            cpu_ms=(time.thread_time() - c0) * 1e3)

    def start(self, on_result: Callable[[LiveSegments], None]) -> LiveWorker:
        def done(idx: int, res: LiveSegments, lat: float) -> None:
            res.latency_ms = lat * 1e3
            on_result(res)
        self.worker = LiveWorker(self.classify, done, maxsize=1, keep="newest", name="live-segments", nice=5)
        return self.worker

    def offer(self, idx: int) -> bool:
        if self.worker is None:
            raise RuntimeError("LiveClassifier.start() first")
        return self.worker.offer(idx, idx)

    def stop(self) -> None:
        if self.worker is not None:
            self.worker.stop()
            self.worker = None
