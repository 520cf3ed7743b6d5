"""The next frame's picture, made off the GUI thread while this one is shown: one worker thread and at
most one frame waiting, keyed by (frame index, how the view draws). A key that no longer matches (the
user changed the levels, the mode or the filter meanwhile) is thrown away, never shown."""

from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor
from typing import Callable, Hashable

import numpy as np


class FramePrefetch:
    """One frame's picture in the making at a time; `take` hands it over if it is the one asked for."""

    def __init__(self, name: str = "sonar-prefetch"):
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix=name)
        self._pending: tuple[tuple[int, Hashable], Future] | None = None
        self.hits = 0                    # pictures taken ready-made (the playback benchmark reads them)

    def pending_for(self, index: int, key: Hashable) -> bool:
        cur = self._pending
        return cur is not None and cur[0] == (index, key)

    def submit(self, index: int, key: Hashable, make: Callable[[], np.ndarray | None]) -> None:
        """Start making frame `index`'s picture; safe from any thread. Does nothing once shut down."""
        try:
            self._pending = ((index, key), self._pool.submit(make))
        except RuntimeError:             # the view is closing: its pool is shut down
            pass

    def take(self, index: int, key: Hashable, timeout_s: float = 0.5) -> np.ndarray | None:
        """The picture of frame `index` drawn as `key`, if that is what is waiting (else None, and the
        waiting one is dropped)."""
        pf, self._pending = self._pending, None
        if pf is None:
            return None
        (idx, k), fut = pf
        if idx != index or k != key:
            fut.cancel()
            return None
        try:
            out = fut.result(timeout=timeout_s)
        except Exception:
            return None
        if out is not None:
            self.hits += 1
        return out

    def shutdown(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)
