"""Live scoring: each arriving frame's informative-frame score from a bounded worker (core/live/worker.py) that
drops and counts frames when it is behind instead of lagging."""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..live.worker import LiveWorker


class LiveScorer(LiveWorker):
    def __init__(self, score_fn: Callable[[np.ndarray], float], on_score: Callable[[int, float, float], None],
                 maxsize: int = 2):
        super().__init__(score_fn, on_score, maxsize=maxsize, keep="oldest", name="live-scorer", nice=10)

    @property
    def scored(self) -> int:
        return self.done

    def stats(self) -> dict:
        d = super().stats()
        d["scored"] = d.pop("done")
        return d
