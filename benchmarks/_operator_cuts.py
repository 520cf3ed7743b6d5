"""A stand-in operator who splits loose segments (K, two clicks on a line) instead of leaving them
unlabelled: for a peak-rule segment that holds an object and floor beside it, the straight cut that
keeps most of the object in a part at least `share` object; the part is labelled, the floor part
deleted (Delete). Used by bench_learned_segmenter.py --split-loose."""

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


def split_loose_segments(s, frames, masks, names, share: float, min_object_px: int = 20) -> dict:
    """Split every unlabelled segment of the frames that holds at least min_object_px cells of one
    object but is less than `share` object; label the part that is now tight, delete the others."""
    from sonardesk.core.segments.pipeline import frame_segments
    from sonardesk.core.segments.split import split_segment
    from sonardesk.core.session import AddClass, DeleteDrawnSegment, LabelSegments
    tried = split = labelled = 0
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
            cut = best_cut(f, b, be, under == k, share)
            if cut is None:
                continue
            split += 1
            for pid in split_segment(s, g.id, cut):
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
    return {"loose_segments": tried, "split": split, "parts_labelled": labelled,
            "seconds": round(time.perf_counter() - t0, 1)}
