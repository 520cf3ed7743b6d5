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


class LiveScorerChild:
    """The child process's worker (core/live/child.py): scores a ping read from the session file itself,
    so the window's process keeps its cores and its GIL for the display and the recorder."""

    def __init__(self, path: str, weights: bytes, origin: str):
        import torch

        from ..session.session import Session
        from .scoring import FrameScorer
        self.session = Session.open(path, check=False)
        self.scorer = FrameScorer.from_bytes(weights, origin, f"{path} live weights")
        torch.set_num_threads(1)                 # one core for live scoring, the other for the window
        self.warnings: list[str] = []

    def __call__(self, idx: int) -> float:
        if idx >= len(self.session.frames):
            self.session.frames.sync()           # a live recording: the window appended it
        return self.scorer.score_one(self.session.frames[idx].intensity)


def open_live_scorer(path: str, weights: bytes, origin: str) -> LiveScorerChild:
    return LiveScorerChild(path, weights, origin)


def start_live_scorer(session, choice, on_score: Callable[[int, float, float], None], priority=None):
    """Live informative scoring in a child process (offer(idx, idx)); on_score(idx, score, latency s).
    Returns (the process, the WeightsId its scores are stored under)."""
    from ..live.process import LiveProcess
    from .scoring import default_weights_path
    from .weights import chosen
    c = choice or chosen(session)
    data = default_weights_path().read_bytes() if c.model_id is None else session.model_blob(c.model_id)
    proc = LiveProcess("sonardesk.core.informative.live:open_live_scorer", (str(session.path), data, c.id.origin),
                       on_score, name="live-scorer", priority=priority)
    return proc, c.id
