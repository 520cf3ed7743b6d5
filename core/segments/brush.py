"""A round brush for the last few cells: paint a dim edge the peak rule left out onto a segment, or
erase a rim of floor it took in, one dab at a time or one stroke at a time (BrushSegment, one undo step
each: a click is a dab, a drag is a stroke).

Redraw (drawn.py) replaces a whole shape and split (split.py) cuts along a line; the brush is for
shapes that are right but for their edge. A dab is a disc in the imaging plane, as it looks on the fan
(not in range x beam cells, whose width grows with range), and holds every cell whose centre lies in it;
a stroke is the union of dabs along its path, close enough that no cell between two mouse positions is
skipped however fast the mouse moved.
The result is a drawn segment that keeps the class a person gave the old one."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..session import BrushSegment, Session
from .segmenter import Segment

BRUSH_RADII_M = (0.02, 0.04, 0.06, 0.1, 0.15, 0.25, 0.4, 0.6, 1.0)   # [ and ] step through these
DEFAULT_RADIUS_M = 0.1


def dab_cells(frame, centre: tuple[float, float], radius_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(bins, beams) of the cells whose centres lie within radius_m of centre ((r m, theta rad)) in the
    imaging plane; at least the cell under the centre when the disc is smaller than a cell."""
    r0, t0 = (float(v) for v in centre)
    if not (np.isfinite(r0) and np.isfinite(t0)) or not radius_m > 0:
        raise InputError(f"a brush dab needs a finite centre and a radius above 0 (got r {r0}, radius {radius_m})")
    ranges, bearings = np.asarray(frame.ranges, np.float64), np.asarray(frame.bearings, np.float64)
    # only the rows and columns the disc can reach: a dab costs the same on any frame size
    rows = np.flatnonzero(np.abs(ranges - r0) <= radius_m)
    half = np.arcsin(min(1.0, radius_m / max(r0 - radius_m, 1e-6))) if r0 > radius_m else np.pi
    cols = np.flatnonzero(np.abs(bearings - t0) <= half + 1e-9)
    x0, y0 = r0 * np.sin(t0), r0 * np.cos(t0)
    if rows.size and cols.size:
        R, T = np.meshgrid(ranges[rows], bearings[cols], indexing="ij")
        inside = np.hypot(R * np.sin(T) - x0, R * np.cos(T) - y0) <= radius_m
        b, m = np.nonzero(inside)
        bins, beams = rows[b], cols[m]
    else:
        bins = beams = np.zeros(0, np.int64)
    if bins.size == 0:                      # a disc between cell centres: the nearest cell
        i, j = int(np.argmin(np.abs(ranges - r0))), int(np.argmin(np.abs(bearings - t0)))
        dr = abs(ranges[1] - ranges[0]) if ranges.size > 1 else 0.0
        dt = abs(bearings[1] - bearings[0]) if bearings.size > 1 else 0.0
        if abs(ranges[i] - r0) > radius_m + dr or abs(bearings[j] - t0) > half + dt:
            raise InputError(f"the dab at r {r0:.2f} m, {np.degrees(t0):+.1f}° lies outside the fan "
                             f"({ranges[0]:.2f}-{ranges[-1]:.2f} m, {np.degrees(bearings[0]):+.1f}° to "
                             f"{np.degrees(bearings[-1]):+.1f}°)")
        bins, beams = np.array([i]), np.array([j])
    return bins.astype(np.int32), beams.astype(np.int32)


def stroke_cells(frame, path, radius_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(bins, beams) of the cells a stroke of the brush covers: dabs along the path ((r m, theta rad)
    points, in order), spaced a quarter radius apart in the imaging plane. A stretch of the path off the
    fan covers nothing; a path wholly off it is a one-line error."""
    pts = [(float(r), float(t)) for r, t in path]
    if not pts:
        raise InputError("a brush stroke needs at least one point")
    xy = np.array([(r * np.sin(t), r * np.cos(t)) for r, t in pts], np.float64)
    centres = [xy[:1]]
    for a, b in zip(xy[:-1], xy[1:]):
        n = max(1, int(np.ceil(np.hypot(*(b - a)) / (0.25 * radius_m))))
        centres.append(a + (b - a) * (np.arange(1, n + 1)[:, None] / n))
    c = np.concatenate(centres)
    cells: set[tuple[int, int]] = set()
    last: InputError | None = None
    for x, y in c:
        try:
            b, m = dab_cells(frame, (float(np.hypot(x, y)), float(np.arctan2(x, y))), radius_m)
        except InputError as e:
            last = e
            continue
        cells.update(zip(b.tolist(), m.tolist()))
    if not cells:
        raise last or InputError("the stroke covers no cell of the fan")
    b, m = (np.array(v, np.int32) for v in zip(*sorted(cells)))
    return b, m


def brushed(frame, bins: np.ndarray, beams: np.ndarray, centre, radius_m: float,
            erase: bool = False) -> Segment:
    """The segment's cells with one dab (centre: (r, theta)) or one stroke (centre: a path of them) added
    or taken away, as a Segment (peak: its brightest cell); a one-line error where it changes nothing or
    would leave no cell."""
    have = {(int(b), int(m)) for b, m in zip(bins, beams)}
    stroke = np.ndim(centre) == 2
    got = stroke_cells(frame, centre, radius_m) if stroke else dab_cells(frame, centre, radius_m)
    dab = set(zip(*(a.tolist() for a in got)))
    what = "stroke" if stroke else "dab"
    cells = have - dab if erase else have | dab
    if cells == have:
        raise InputError(f"the {what} misses the segment: erase on its cells" if erase else
                         f"the {what} lies wholly inside the segment: paint on its edge, where cells are missing")
    if not cells:
        raise InputError(f"the {what} would erase every cell of the segment: Delete takes a drawn segment away")
    b, m = (np.array(v, np.int32) for v in zip(*sorted(cells)))
    I = np.asarray(frame.intensity, np.float64)[b, m]
    j = int(np.argmax(I))
    return Segment(b, m, (int(b[j]), int(m[j])), float(I[j]))


def brush_segment(session: Session, segment_id: int, centre, radius_m: float, erase: bool = False) -> int:
    """Paint (or erase) one dab ((r, theta)) or one stroke (a path of them) on the segment, one undoable
    command; the new drawn segment's id."""
    from .drawn import segment_cells, segment_command
    frame_idx, f, bins, beams, bridge = segment_cells(session, segment_id)
    new = brushed(f, bins, beams, centre, radius_m, erase)
    cmd = session.commands.push(BrushSegment(int(segment_id), segment_command(frame_idx, f, new, bridge), erase=erase,
                                             stroke=bool(np.ndim(centre) == 2)))
    return int(cmd.segment_id)
