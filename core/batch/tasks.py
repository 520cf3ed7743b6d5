"""What a worker runs: one frame range of one session, read from the session file itself (a path, never
frame arrays through the scheduler), results returned to the client that writes them. Pure functions of
(path, range, parameters): the single-process loop calls the very same ones."""

from __future__ import annotations

import os
from functools import lru_cache

import numpy as np


class _Reader:
    """A worker keeps the few sessions it reads open (opening one costs tens of ms, a task a few hundred):
    frames never change under it, and each query sees what the client has committed since."""

    def __init__(self, path: str):
        self.path = path

    def __enter__(self):
        return _session(self.path)

    def __exit__(self, *exc):
        return False


@lru_cache(maxsize=8)
def _session(path: str):
    from ..session import Session
    return Session.open(path, check=False)


def _open(path: str) -> _Reader:
    return _Reader(path)


def segment_range(path: str, lo: int, hi: int, params: dict) -> list[tuple[int, list]]:
    """Frames [lo, hi): per frame its segment records (bbox JSON, n_px, packed mask, features JSON)."""
    from ..segments.params import SegmentationParams
    import json

    from ..segments.pipeline import _pack, pattern_for, segment_frame
    p = SegmentationParams.from_dict(params)
    out = []
    with _open(path) as s:
        patterns: dict = {}                 # one read a geometry per task, not one a frame
        for i in range(lo, hi):
            g = s.frames.geometry_id(i)
            if g not in patterns:
                patterns[g] = pattern_for(s, i, estimate=False)
            segs, feats = segment_frame(s, i, p, patterns[g])
            recs = []
            for g, d in zip(segs, feats):
                bbox, blob = _pack(g)
                recs.append((bbox, int(g.n_px), blob, json.dumps(d)))
            out.append((i, recs))
    return out


@lru_cache(maxsize=4)
def _scorer(weights: str | None):
    import torch

    from ..informative.scoring import FrameScorer
    sc = FrameScorer.load(weights)
    torch.set_num_threads(int(os.environ.get("SONARDESK_WORKER_THREADS", torch.get_num_threads())))
    return sc


def score_range(path: str, lo: int, hi: int, weights: str | None) -> tuple[int, int, np.ndarray]:
    """Frames [lo, hi) scored by the weights at `weights` (None: the bundled ones)."""
    sc = _scorer(weights)
    with _open(path) as s:
        v = sc.score_frames(s.frames[i] for i in range(lo, hi))
    return lo, hi, np.asarray(v, np.float64)


def die_once(marker: str) -> None:
    """Tests and benchmarks: kill this worker process the first time (the marker file says it happened)."""
    if not os.path.exists(marker):
        open(marker, "w").close()
        os._exit(9)


def import_one(source: str, out: str, options: dict) -> dict:
    """One log into one new session (written to OUT.partial, renamed when whole: the task's own file)."""
    from ..io import import_source
    return import_source(source, out, **options)


def prepare_frames(path: str, indices: list[int]) -> np.ndarray:
    """The network inputs (prepared, 96 x 96 float32) of the given frames: what training needs of them."""
    from ..informative.data import prepare_many
    with _open(path) as s:
        return prepare_many(s.frames[int(i)] for i in indices)
