"""Splitting a segment in two along a line the operator draws across it, and joining pieces into one.

The peak rule grows a dim object into the bright floor band beside it, and two objects that touch come
out as one segment. Redrawing (drawn.py) replaces a segment by an outline; a cut is quicker where the
segment is right but for a second thing joined to it: two clicks across the join, and the cells on
either side become two segments of the operator's (SplitSegment), each keeping the class a person gave
the whole. The line runs straight in the imaging plane, as it looks on the fan, and on past its ends.
The other way round, the rule cuts an object into pieces (a chain's links, a tyre's two walls): joining
makes them one segment of the operator's (JoinSegments)."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..errors import InputError
from ..session import JoinSegments, Session, SplitSegment
from .segmenter import Segment


def side_of_cut(frame, bins: np.ndarray, beams: np.ndarray, cut: Sequence[tuple[float, float]]) -> np.ndarray:
    """True for the cells (bins, beams) whose centres lie left of the line a -> b ((r m, theta rad) points),
    seen from a towards b in the imaging plane (x to starboard, y ahead)."""
    (ra, ta), (rb, tb) = cut
    ax, ay, bx, by = ra * np.sin(ta), ra * np.cos(ta), rb * np.sin(tb), rb * np.cos(tb)
    if np.hypot(bx - ax, by - ay) < 1e-9:
        raise InputError("a cut needs two different points")
    r, t = frame.ranges[bins], frame.bearings[beams]
    return (bx - ax) * (r * np.cos(t) - ay) - (by - ay) * (r * np.sin(t) - ax) > 0


def split_parts(frame, bins: np.ndarray, beams: np.ndarray, cut: Sequence[tuple[float, float]]) -> list[Segment]:
    """The segment's cells on either side of the cut as two Segments, the larger first (peak: each
    part's brightest cell); a one-line error where the line does not pass through the segment."""
    cut = [(float(r), float(t)) for r, t in cut]
    if len(cut) != 2 or not np.all(np.isfinite(cut)):
        raise InputError(f"a cut is a line of 2 finite (range, bearing) points, got {len(cut)}")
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
