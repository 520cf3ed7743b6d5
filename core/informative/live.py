"""Live scoring: a bounded pipeline that never makes the viewer wait. Frames are offered as they arrive;
when the scorer is busy and its queue is full, the frame is dropped and counted instead of lagging."""

from __future__ import annotations

import queue
import threading
import time
from typing import Callable

import numpy as np


class LiveScorer:
    def __init__(self, score_fn: Callable[[np.ndarray], float], on_score: Callable[[int, float, float], None],
                 maxsize: int = 2):
        self.score_fn = score_fn
        self.on_score = on_score             # (frame index, n_info, latency s) from the worker thread
        self.q: queue.Queue = queue.Queue(maxsize=maxsize)
        self.dropped = 0
        self.scored = 0
        self.latencies: list[float] = []
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, name="live-scorer", daemon=True)
        self._t.start()

    def offer(self, frame_idx: int, intensity: np.ndarray) -> bool:
        try:
            self.q.put_nowait((frame_idx, intensity, time.perf_counter()))
            return True
        except queue.Full:
            self.dropped += 1
            return False

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                idx, a, t0 = self.q.get(timeout=0.1)
            except queue.Empty:
                continue
            s = self.score_fn(a)
            lat = time.perf_counter() - t0
            self.scored += 1
            self.latencies.append(lat)
            self.on_score(idx, s, lat)

    def stop(self) -> None:
        self._stop.set()
        self._t.join(timeout=2)

    def stats(self) -> dict:
        lat = np.array(self.latencies) * 1e3
        return {"scored": self.scored, "dropped": self.dropped,
                "latency_ms_p50": float(np.percentile(lat, 50)) if lat.size else None,
                "latency_ms_p99": float(np.percentile(lat, 99)) if lat.size else None}
