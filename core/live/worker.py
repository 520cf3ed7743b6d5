"""A bounded worker for live work on frames as they arrive (scoring, segmenting): it never makes the
viewer wait. Frames are offered from the display or the sonar driver; the work runs on its own thread.
When the worker is behind, a frame is dropped and counted instead of queueing up lag: either the new
one ("oldest" kept: every result is for a frame in arrival order) or the one waiting ("newest" kept:
what the operator sees next is as fresh as possible)."""

from __future__ import annotations

import os
import queue
from collections import deque
import threading
import time
from typing import Any, Callable

import numpy as np


class LiveWorker:
    def __init__(self, work: Callable[[Any], Any], on_result: Callable[[int, Any, float], None],
                 maxsize: int = 2, keep: str = "oldest", name: str = "live-worker", nice: int = 0):
        if keep not in ("oldest", "newest"):
            raise ValueError(f"keep must be 'oldest' or 'newest', not {keep!r}")
        self.work = work
        self.on_result = on_result           # (frame index, result, latency s), called on the worker thread
        self.keep = keep
        self.nice = nice                     # > 0: this thread yields the cores to the display and the recorder
        self.q: queue.Queue = queue.Queue(maxsize=maxsize)
        self.dropped = 0
        self.done = 0
        self.latencies: deque[float] = deque(maxlen=20_000)     # bounded: a dive runs for hours
        self.errors: list[str] = []
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, name=name, daemon=True)
        self._t.start()

    def offer(self, frame_idx: int, item: Any) -> bool:
        """Queue one frame's input; False when a frame had to be dropped for it (or it was)."""
        entry = (frame_idx, item, time.perf_counter())
        try:
            self.q.put_nowait(entry)
            return True
        except queue.Full:
            self.dropped += 1
            if self.keep == "oldest":
                return False
            try:
                self.q.get_nowait()              # the stale one waiting goes
            except queue.Empty:
                pass
            try:
                self.q.put_nowait(entry)
            except queue.Full:
                pass
            return False

    def _run(self) -> None:
        if self.nice:
            try:                              # Linux schedules threads: the niceness is this thread's alone
                os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), self.nice)
            except (AttributeError, OSError):
                pass
        while not self._stop.is_set():
            try:
                idx, item, t0 = self.q.get(timeout=0.1)
            except queue.Empty:
                continue
            try:
                result = self.work(item)
            except Exception as e:               # a bad frame must not kill live work; it is reported
                self.errors.append(f"frame {idx}: {e}")
                continue
            lat = time.perf_counter() - t0
            self.done += 1
            self.latencies.append(lat)
            self.on_result(idx, result, lat)

    def idle(self) -> bool:
        return self.q.empty()

    def stop(self) -> None:
        self._stop.set()
        self._t.join(timeout=2)

    def stats(self) -> dict:
        lat = np.array(self.latencies) * 1e3
        return {"done": self.done, "dropped": self.dropped, "errors": len(self.errors),
                "latency_ms_p50": float(np.percentile(lat, 50)) if lat.size else None,
                "latency_ms_p99": float(np.percentile(lat, 99)) if lat.size else None}
