"""Segments the operator outlines: the polar cells inside a polygon drawn on the view.

An object the segmenter missed (too dim, merged into the floor) can still be labelled, and so teach the
namers and the learned segmenter, once the operator draws round it. The outline is a polygon of (range m,
bearing rad) vertices with straight sides in the imaging plane, as it looks on the fan; a cell belongs to it
when its centre lies inside (even-odd rule), so a side never takes half a cell."""

from __future__ import annotations

import json
from typing import Sequence

import numpy as np

from ..errors import InputError
from ..session import DrawSegment, RedrawSegment, Session
from ..sonar import PolarFrame
from .segmenter import Segment


def inside_polygon(x: np.ndarray, y: np.ndarray, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """Which points (x, y) lie inside the polygon (px, py) (even-odd rule, vectorised over the points)."""
    inside = np.zeros(np.shape(x), bool)
    n = len(px)
    for i in range(n):
        x1, y1, x2, y2 = px[i], py[i], px[(i + 1) % n], py[(i + 1) % n]
        if y1 == y2:
            continue
        crosses = (y1 > y) != (y2 > y)
        at = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
        inside ^= crosses & (x < at)
    return inside


def _nearest_range(px: np.ndarray, py: np.ndarray) -> float:
    """The least distance from the sonar (the origin) to the polygon's sides."""
    ax, ay, bx, by = px, py, np.roll(px, -1), np.roll(py, -1)
    dx, dy = bx - ax, by - ay
    t = np.clip(-(ax * dx + ay * dy) / np.maximum(dx * dx + dy * dy, 1e-300), 0.0, 1.0)
    return float(np.hypot(ax + t * dx, ay + t * dy).min())


def outline_cells(frame: PolarFrame, outline: Sequence[tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
    """(bins, beams) of the frame's cells whose centres lie inside the outline ((r m, theta rad) vertices)."""
    v = np.asarray(outline, np.float64)
    if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3:
        raise InputError(f"an outline needs at least 3 (range, bearing) points, got {len(v) if v.ndim else 0}")
    if not np.all(np.isfinite(v)):
        raise InputError("an outline's points must be finite ranges and bearings")
    px, py = v[:, 0] * np.sin(v[:, 1]), v[:, 0] * np.cos(v[:, 1])
    r_lo, r_hi = _nearest_range(px, py), v[:, 0].max()     # a side can pass nearer the sonar than its ends
    b_sel = np.nonzero((frame.ranges >= r_lo - 1e-9) & (frame.ranges <= r_hi + 1e-9))[0]
    t_lo, t_hi = v[:, 1].min(), v[:, 1].max()      # along a side the bearing runs between its ends' bearings...
    if inside_polygon(np.zeros(1), np.zeros(1), px, py)[0]:          # ...unless the outline holds the sonar
        t_lo, t_hi = -np.inf, np.inf
    m_sel = np.nonzero((frame.bearings >= t_lo - 1e-9) & (frame.bearings <= t_hi + 1e-9))[0]
    if not b_sel.size or not m_sel.size:
        return np.zeros(0, np.int32), np.zeros(0, np.int32)
    B, M = np.meshgrid(b_sel, m_sel, indexing="ij")
    r, t = frame.ranges[B], frame.bearings[M]
    ok = inside_polygon(r * np.sin(t), r * np.cos(t), px, py)
    return B[ok].astype(np.int32), M[ok].astype(np.int32)


def drawn_segment(frame: PolarFrame, outline: Sequence[tuple[float, float]]) -> Segment:
    """The outline as a Segment (peak: its brightest cell). A one-line error when it holds no cell."""
    bins, beams = outline_cells(frame, outline)
    if not bins.size:
        raise InputError("the outline holds no cell of the frame: draw round the object, inside the fan")
    I = np.asarray(frame.intensity, np.float64)[bins, beams]
    j = int(np.argmax(I))
    return Segment(bins, beams, (int(bins[j]), int(beams[j])), float(I[j]))


def draw_segment(session: Session, frame_idx: int, outline: Sequence[tuple[float, float]]) -> int:
    """Store the outline as a segment of the frame (one undoable command) and return its id. The frame's
    own segments are made first if they were not yet, so drawing never stands in for the segmenter."""
    cmd = session.commands.push(_draw_command(session, frame_idx, outline))
    return int(cmd.segment_id)


def redraw_segment(session: Session, segment_id: int, frame_idx: int, outline: Sequence[tuple[float, float]]) -> int:
    """Replace a segment of the frame by the outline (one undoable command, RedrawSegment): the new drawn
    segment takes the old one's class; a drawn old one is deleted, the segmenter's left unlabelled.
    Returns the new segment's id."""
    cmd = session.commands.push(RedrawSegment(int(segment_id), _draw_command(session, frame_idx, outline)))
    return int(cmd.segment_id)


def _draw_command(session: Session, frame_idx: int, outline: Sequence[tuple[float, float]]) -> DrawSegment:
    """The command that stores the outline as a segment of the frame (its own segments made first)."""
    from .pipeline import ensure_frame_segments
    if not 0 <= int(frame_idx) < len(session):
        raise InputError(f"frame {frame_idx}: the session has frames 0-{len(session) - 1}")
    ensure_frame_segments(session, int(frame_idx))
    f = session.frames[int(frame_idx)]
    return segment_command(int(frame_idx), f, drawn_segment(f, outline))


def segment_cells(session: Session, segment_id: int) -> tuple[int, PolarFrame, np.ndarray, np.ndarray, int]:
    """(frame index, frame, bins, beams, bridge) of a stored segment, for the tools that reshape one
    (split, brush); a one-line error for an unknown id. The bridge is the gap the segmenter grew it
    across (outline.py): its parts keep it, so their outline and shape features are taken as its were."""
    from .pipeline import frame_segments
    frame_idx = session.segment_frame(int(segment_id))
    if frame_idx is None:
        raise InputError(f"segment {segment_id}: no such segment")
    g = next(g for g in frame_segments(session, frame_idx) if g.id == int(segment_id))
    bins, beams = g.pixels()
    return (frame_idx, session.frames[frame_idx], np.asarray(bins), np.asarray(beams),
            int(g.features.get("bridge", 0)))


def segment_command(frame_idx: int, frame: PolarFrame, seg: Segment, bridge: int = 0) -> DrawSegment:
    """The command that stores a segment of the frame as the operator's (packed and described); bridge:
    the gap of the segment(s) it was made from, kept so its outline closes as theirs did."""
    from .pipeline import _pack
    from .features import describe_all
    seg.bridge = max(int(seg.bridge), int(bridge))
    bbox, blob = _pack(seg)
    return DrawSegment(int(frame_idx), bbox, seg.n_px, blob, json.dumps(describe_all(frame, [seg])[0]))


def outline_round(frame: PolarFrame, region: np.ndarray) -> list[tuple[float, float]]:
    """The outline a person would draw round a region of cells (bins x beams booleans), a quarter cell
    outside it, as (r m, theta rad) points: the outer contour of the region at twice the resolution, so
    the region's cell centres lie inside it and its neighbours' outside. Stands in for an operator."""
    import cv2
    fine = cv2.resize(np.asarray(region, np.uint8), None, fx=2, fy=2, interpolation=cv2.INTER_NEAREST)
    contours, _ = cv2.findContours(fine, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        raise InputError("no region to outline")
    c = max(contours, key=cv2.contourArea)[:, 0, :].astype(np.float64) / 2 - 0.25     # (beam, bin), in cells
    r = np.interp(c[:, 1], np.arange(frame.n_bins), frame.ranges)
    t = np.interp(c[:, 0], np.arange(frame.n_beams), frame.bearings)
    return list(zip(r.tolist(), t.tolist()))
