"""Which stored segment a click on the sonar view means: the one under it, else the nearest within a few
screen pixels (thin segments, an arc a few cells wide, are hard to hit)."""

from __future__ import annotations

import numpy as np

from sonardesk.core.segments.pipeline import StoredSegment


def segment_at(view, segments: list[StoredSegment], r: float, theta: float, reach_px: float = 8.0) -> int | None:
    """The id of the segment the click at (r m, theta rad) falls on, or of the nearest within reach_px."""
    f = view.frame if view is not None else None
    if f is None or not segments:
        return None
    b = int(np.clip(np.rint(np.interp(r, f.ranges, np.arange(f.n_bins))), 0, f.n_bins - 1))
    m = int(np.clip(np.rint(np.interp(theta, f.bearings, np.arange(f.n_beams))), 0, f.n_beams - 1))
    for g in segments:
        if g.contains(b, m):
            return g.id
    x0, y0 = view.to_view(r, theta)
    px, py = view.plot.vb.viewPixelSize()
    best, best_d = None, reach_px
    for g in segments:
        gb, gm = g.pixels()
        x, y = view.to_view(f.ranges[gb], f.bearings[gm])
        d = float(np.min(np.hypot((np.asarray(x) - x0) / px, (np.asarray(y) - y0) / py)))
        if d < best_d:
            best, best_d = g.id, d
    return best
