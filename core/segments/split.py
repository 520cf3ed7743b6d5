"""Splitting a segment in two along a line the operator draws across it, and joining pieces into one.

The peak rule grows a dim object into the bright floor band beside it, and two objects that touch come
out as one segment. Redrawing (drawn.py) replaces a segment by an outline; a cut is quicker where the
segment is right but for a second thing joined to it: two clicks across the join (or a drag along it,
for a join that curves, as an object's edge along the floor band does), and the cells on either side
become two segments of the operator's (SplitSegment), each keeping the class a person gave the whole.
The cut runs straight between its points in the imaging plane, as it looks on the fan, and on past its
two ends along its first and last stretch.
The other way round, the rule cuts an object into pieces (a chain's links, a tyre's two walls): joining
makes them one segment of the operator's (JoinSegments)."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..errors import InputError
from ..session import JoinSegments, Session, SplitSegment
from .segmenter import Segment


def side_of_cut(frame, bins: np.ndarray, beams: np.ndarray, cut: Sequence[tuple[float, float]]) -> np.ndarray:
    """True for the cells (bins, beams) whose centres lie left of the cut ((r m, theta rad) points, two for
    a straight line, more for a bent or freehand one), seen along it from its first point, in the imaging
    plane (x to starboard, y ahead). Each cell takes the side of the stretch of the cut nearest it; one
    nearest a bend lies on the outside of the bend. The first and last stretches run on past the ends."""
    xy = np.array([(r * np.sin(t), r * np.cos(t)) for r, t in cut], np.float64)
    keep = np.r_[True, np.hypot(*np.diff(xy, axis=0).T) > 1e-9]
    xy = xy[keep]                                           # repeated points (a mouse held still) drop out
    if len(xy) < 2:
        raise InputError("a cut needs two different points")
    r, t = frame.ranges[bins], frame.bearings[beams]
    q = np.stack([r * np.sin(t), r * np.cos(t)], -1)
    n = len(xy) - 1
    best = np.full(len(q), np.inf)
    left = np.zeros(len(q), bool)
    for k in range(n):
        a, d = xy[k], xy[k + 1] - xy[k]
        u = ((q - a) @ d) / float(d @ d)
        uc = np.clip(u, -np.inf if k == 0 else 0.0, np.inf if k == n - 1 else 1.0)
        dist = np.hypot(*(q - (a + uc[:, None] * d)).T)
        side = d[0] * (q[:, 1] - a[1]) - d[1] * (q[:, 0] - a[0]) > 0
        # nearest the bend at this stretch's end: the outside of the bend (right of a left turn)
        if k < n - 1:
            e = xy[k + 2] - xy[k + 1]
            turn = d[0] * e[1] - d[1] * e[0]
            if abs(turn) > 1e-12:
                side = np.where(u >= 1.0, turn < 0, side)
        if k > 0:
            p = xy[k] - xy[k - 1]
            turn = p[0] * d[1] - p[1] * d[0]
            if abs(turn) > 1e-12:
                side = np.where(u <= 0.0, turn < 0, side)
        closer = dist < best - 1e-12
        best = np.where(closer, dist, best)
        left = np.where(closer, side, left)
    return left


def split_parts(frame, bins: np.ndarray, beams: np.ndarray, cut: Sequence[tuple[float, float]]) -> list[Segment]:
    """The segment's cells on either side of the cut as two Segments, the larger first (peak: each
    part's brightest cell); a one-line error where the line does not pass through the segment."""
    cut = [(float(r), float(t)) for r, t in cut]
    if len(cut) < 2 or not np.all(np.isfinite(cut)):
        raise InputError(f"a cut is a line of at least 2 finite (range, bearing) points, got {len(cut)}")
    left = side_of_cut(frame, bins, beams, cut)
    if left.all() or not left.any():
        raise InputError("the line does not cross the segment: draw it through the segment, across the join")
    I = np.asarray(frame.intensity, np.float64)
    parts = []
    for keep in (left, ~left):
        b, m = bins[keep].astype(np.int32), beams[keep].astype(np.int32)
        j = int(np.argmax(I[b, m]))
        parts.append(Segment(b, m, (int(b[j]), int(m[j])), float(I[b[j], m[j]])))
    return sorted(parts, key=lambda g: -g.n_px)


def split_segment(session: Session, segment_id: int, cut: Sequence[tuple[float, float]]) -> list[int]:
    """Split the segment along the cut (one undoable command); the parts' ids, the larger first."""
    from .drawn import segment_cells, segment_command
    frame_idx, f, bins, beams, bridge = segment_cells(session, segment_id)
    a, b = (segment_command(frame_idx, f, p, bridge) for p in split_parts(f, bins, beams, cut))
    cmd = session.commands.push(SplitSegment(int(segment_id), a, [b]))
    return [int(d.segment_id) for d in cmd.parts]


def join_segments(session: Session, segment_ids: Sequence[int]) -> int:
    """Join segments of one frame into one (one undoable command): its id. It takes the first class a
    person gave any of them, in the order given."""
    from .drawn import segment_command
    from .pipeline import frame_segments
    ids = list(dict.fromkeys(int(i) for i in segment_ids))
    if len(ids) < 2:
        raise InputError("joining needs at least two different segments")
    frames = {i: session.segment_frame(i) for i in ids}
    missing = [i for i, f in frames.items() if f is None]
    if missing:
        raise InputError(f"segment {missing[0]}: no such segment")
    if len(set(frames.values())) > 1:
        raise InputError(f"segments {', '.join(map(str, ids))} lie on frames {', '.join(str(frames[i]) for i in ids)}: "
                         "only segments of one ping are joined")
    frame_idx = frames[ids[0]]
    by_id = {g.id: g for g in frame_segments(session, frame_idx)}
    cells = {}
    for i in ids:
        b, m = by_id[i].pixels()
        cells.update(((int(x), int(y)), None) for x, y in zip(np.asarray(b), np.asarray(m)))
    bins, beams = (np.array(v, np.int32) for v in zip(*sorted(cells)))
    f = session.frames[frame_idx]
    I = np.asarray(f.intensity, np.float64)[bins, beams]
    j = int(np.argmax(I))
    joined = Segment(bins, beams, (int(bins[j]), int(beams[j])), float(I[j]))
    bridge = max(int(by_id[i].features.get("bridge", 0)) for i in ids)
    cmd = session.commands.push(JoinSegments(ids[0], segment_command(frame_idx, f, joined, bridge), also=ids[1:]))
    return int(cmd.segment_id)
