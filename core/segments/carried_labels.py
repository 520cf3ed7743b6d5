"""The operator's classes carried to the segments the chosen segmenter makes, for the CNN namer to learn
from: a namer must learn from the segments it will be given. The labelled frames keep the segments they
were labelled on (the peak rule's, or outlines the operator drew), but once a learned segmenter is the
session's, the namer names *its* segments, which are shaped otherwise. On the real watertank frames a
CNN taught on the operator's outlines named the learned segmenter's segments at 74 % per class, and
taught on the same classes carried to that segmenter's own segments at 88 %, as mask labels give
(benchmarks/bench_learned_segmenter.py --name-from-labels).

Each of the segmenter's segments of a labelled frame takes the class of the labelled pixels it lies on
at least half (the most common one); segments mostly off the operator's labels teach nothing, as an
unlabelled segment does not. Only the operator's training labels (LabelSource.is_training) are carried."""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..session.session import Session
from .segmenter import Segment


def carried_segments(session: Session, frame_idx: int, image: np.ndarray,
                     segmenter: Callable[[np.ndarray], list[Segment]], rows: list | None = None
                     ) -> list[tuple[Segment, str]]:
    """(segment, class name) for the segmenter's segments of the frame that lie at least half on pixels
    the operator labelled; image is the frame as the segmenter sees it; rows: session.training_segments()
    where the caller has them already (one query for many frames)."""
    from .pipeline import frame_segments
    rows = [r for r in (session.training_segments() if rows is None else rows) if int(r[3]) == int(frame_idx)]
    if not rows:
        return []
    names = sorted({r[2] for r in rows})
    cls = {r[0]: names.index(r[2]) + 1 for r in rows}
    under = np.zeros(np.shape(image), np.int32)
    for g in frame_segments(session, frame_idx):
        if g.id in cls:
            under[g.pixels()] = cls[g.id]
    out = []
    for seg in segmenter(image):
        on = under[seg.bins, seg.beams]
        lit = on[on > 0]
        if seg.bins.size and lit.size >= 0.5 * seg.bins.size:
            out.append((seg, names[int(np.bincount(lit).argmax()) - 1]))
    return out
