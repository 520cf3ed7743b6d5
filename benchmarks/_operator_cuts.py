"""A stand-in operator who splits loose segments (K, two clicks on a line) instead of leaving them
unlabelled: for a peak-rule segment that holds an object and floor beside it, the straight cut that
keeps most of the object in a part at least `share` object; the part is labelled, the floor part
deleted (Delete). With traced=True the operator drags the cut along the object's edge instead (K and a
drag): the stretch of the object's outline, a quarter cell outside it, that runs past the segment's
floor cells. Used by bench_learned_segmenter.py --split-loose [--traced-cuts]."""

from __future__ import annotations

import time

import numpy as np


def best_cut(frame, bins: np.ndarray, beams: np.ndarray, on_object: np.ndarray, share: float,
             angles: int = 18, offsets: int = 40) -> list[tuple[float, float]] | None:
    """Two (r m, theta rad) points of the straight line (imaging plane) that leaves the largest share of
    the object's cells in a part at least `share` object; None where no line does."""
    r, t = frame.ranges[bins], frame.bearings[beams]
    x, y = r * np.sin(t), r * np.cos(t)
    o = on_object.astype(np.float64)
    total = o.sum()
    best, best_cover = None, 0.0
    for phi in np.linspace(0, np.pi, angles, endpoint=False):
        n = np.array([np.cos(phi), np.sin(phi)])
        p = x * n[0] + y * n[1]
        order = np.argsort(p)
        ps, os_ = p[order], o[order]
        cum = np.cumsum(os_)
        for q in np.unique(np.quantile(ps, np.linspace(0.02, 0.98, offsets))):
            k = int(np.searchsorted(ps, q, side="right"))      # cells 0..k-1 below the line
            if k == 0 or k == len(ps):
                continue
            for n_obj, n_all in ((cum[k - 1], k), (total - cum[k - 1], len(ps) - k)):
                if n_all and n_obj / n_all >= share and n_obj / total > best_cover:
                    best_cover, best = n_obj / total, (phi, q)
    if best is None:
        return None
    phi, q = best
    n, d = np.array([np.cos(phi), np.sin(phi)]), np.array([-np.sin(phi), np.cos(phi)])
    c = q * n + d * float(np.dot(np.c_[x, y].mean(0), d))
    return [(float(np.hypot(*pt)), float(np.arctan2(pt[0], pt[1]))) for pt in (c - 2.0 * d, c + 2.0 * d)]


def traced_cut(frame, bins: np.ndarray, beams: np.ndarray, on_object: np.ndarray, object_mask: np.ndarray,
               spacing_cells: float = 1.0) -> list[tuple[float, float]] | None:
    """The (r m, theta rad) points of a drag along the object's edge where the segment spills off it: the
    longest run of the object's outline (outline_round, a quarter cell outside the object) whose points
    lie within 1.5 cells of one of the segment's cells off the object, a point about every spacing_cells
    cells as a drag leaves them; None where the segment has no such stretch."""
    from sonardesk.core.segments.drawn import outline_round
    off = ~on_object
    if not off.any() or not on_object.any():
        return None
    import cv2
    n, comp = cv2.connectedComponents(np.asarray(object_mask, np.uint8), connectivity=8)
    hit = comp[bins[on_object], beams[on_object]]
    if n < 2 or not (hit > 0).any():
        return None
    # the one object the segment lies on (a frame can hold several of its class)
    pts = np.array(outline_round(frame, comp == int(np.bincount(hit[hit > 0]).argmax())))
    cell = float(abs(frame.ranges[1] - frame.ranges[0]))
    px, py = pts[:, 0] * np.sin(pts[:, 1]), pts[:, 0] * np.cos(pts[:, 1])
    r, t = frame.ranges[bins[off]], frame.bearings[beams[off]]
    cx, cy = r * np.sin(t), r * np.cos(t)
    near = np.zeros(len(pts), bool)
    for k in range(0, len(pts), 256):                       # the outline's points near a floor cell
        d = np.hypot(px[k:k + 256, None] - cx[None], py[k:k + 256, None] - cy[None])
        near[k:k + 256] = d.min(1) <= 1.5 * max(cell, 1e-9)
    if not near.any():
        return None
    if near.all():
        run = np.arange(len(pts))
    else:                                                   # the longest run, round the closed outline
        start = int(np.flatnonzero(~near)[0])
        order = np.roll(np.arange(len(pts)), -start)
        best, cur = [], []
        for i in order:
            cur = cur + [i] if near[i] else []
            if len(cur) > len(best):
                best = cur
        run = np.array(best)
    chosen = run[:: max(1, int(round(2 * spacing_cells)))]      # the outline is at half-cell steps
    if len(chosen) < 2:
        chosen = run[[0, -1]] if len(run) >= 2 else None
    if chosen is None:
        return None
    return [(float(pts[i, 0]), float(pts[i, 1])) for i in chosen]


def split_loose_segments(s, frames, masks, names, share: float, min_object_px: int = 20, traced: bool = False) -> dict:
    """Split every unlabelled segment of the frames that holds at least min_object_px cells of one
    object but is less than `share` object; label the part that is now tight, delete the others."""
    from sonardesk.core.segments.pipeline import frame_segments
    from sonardesk.core.segments.split import split_segment
    from sonardesk.core.session import AddClass, DeleteDrawnSegment, LabelSegments
    tried = split = labelled = straight = 0
    t0 = time.perf_counter()
    for i, m in zip(frames, masks):
        labelled_ids = s.segment_labels(i)
        f = s.frames[i]
        for g in [g for g in frame_segments(s, i) if g.id not in labelled_ids]:
            b, be = (np.asarray(v) for v in g.pixels())
            under = m[b, be]
            on = under[under > 0]
            if on.size < min_object_px:
                continue
            k = int(np.bincount(on).argmax())
            if np.mean(under == k) >= share:
                continue
            tried += 1
            cut = None
            if traced:
                cut = traced_cut(f, b, be, under == k, m == k)
                if cut is not None and not _tight_part(f, b, be, under == k, cut, share):
                    cut = None
            if cut is None:                 # no edge to trace that leaves a tight part: a straight cut
                cut = best_cut(f, b, be, under == k, share)
                straight += cut is not None
            if cut is None:
                continue
            split += 1
            try:
                parts = split_segment(s, g.id, cut)
            except Exception:
                split -= 1
                continue
            for pid in parts:
                pg = next(x for x in frame_segments(s, i) if x.id == pid)
                u = m[pg.pixels()]
                if np.mean(u == k) >= share:
                    name = names.get(k, "object")
                    if s.class_by_name(name) is None:
                        s.commands.push(AddClass(name, "#ffffff"))
                    s.commands.push(LabelSegments([pid], s.class_by_name(name).id))
                    labelled += 1
                else:
                    s.commands.push(DeleteDrawnSegment(pid))
    return {"loose_segments": tried, "split": split, "parts_labelled": labelled, "traced": traced,
            "straight_cuts": straight, "seconds": round(time.perf_counter() - t0, 1)}


def _tight_part(frame, bins, beams, on_object, cut, share: float) -> bool:
    """Whether the cut leaves a part at least `share` object."""
    from sonardesk.core.segments.split import side_of_cut
    try:
        left = side_of_cut(frame, bins, beams, cut)
    except Exception:
        return False
    return any(sel.any() and on_object[sel].mean() >= share for sel in (left, ~left))
