"""Object recall of the segmentation against per-pixel masks, and why each missed object was missed.

Objects are the 8-connected components of each class in the mask (>= `min_object_px`). An object is
found when some segment has at least `hit` of its own pixels on it; a segment is correct when at least
half of its pixels lie on labelled objects. A missed object is given the first reason that holds:

- ``merged``: a segment covers it but lies mostly elsewhere (the object joined the floor's segment);
- ``leaked``: its region grew past MaxSegSize and was discarded (the paper's rule drops it whole);
- ``under MinSegSize``: it would be found without the size limit (one piece below MinSegSize);
- ``split``: it would be found only as several pieces, each below MinSegSize;
- ``too dim``: no peak on it rises h_peak above the running mean (nothing seeds a segment there).
"""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np

from .params import SegmentationParams
from .segmenter import PeakSegmenter, Segment, label_image

REASONS = ("merged", "leaked", "under MinSegSize", "split", "too dim", "not found")


def mask_objects(mask: np.ndarray, min_object_px: int = 20) -> list[tuple[int, np.ndarray]]:
    """(class id, boolean image) of each connected object in a class-id mask."""
    out = []
    for c in np.unique(mask):
        if c == 0:
            continue
        n, comp = cv2.connectedComponents((mask == c).astype(np.uint8), connectivity=8)
        for j in range(1, n):
            obj = comp == j
            if obj.sum() >= min_object_px:
                out.append((int(c), obj))
    return out


def _hits(lab: np.ndarray, obj: np.ndarray, hit: float) -> tuple[bool, float]:
    """(found, fraction of the object covered by segments mostly elsewhere)."""
    found, covered_off = False, 0.0
    for k in np.unique(lab[obj]):
        if not k:
            continue
        on = np.mean(obj[lab == k])
        if on >= hit:
            found = True
        else:
            covered_off += float(np.mean(lab[obj] == k))
    return found, covered_off


def mask_class(mask: np.ndarray, bins: np.ndarray, beams: np.ndarray) -> int | None:
    """The mask class a segment's pixels show: the most common object class under it when at least half
    of it lies on objects (how the benchmarks label segments as an operator would), else None."""
    under = mask[bins, beams]
    on = under[under > 0]
    if under.size == 0 or on.size < 0.5 * under.size:
        return None
    return int(np.bincount(on).argmax())


def _on_objects(segs: list[Segment], mask: np.ndarray) -> list[bool]:
    """Per segment: at least half of its pixels on labelled objects (a correct segment)."""
    return [bool(np.mean(mask[g.bins, g.beams] > 0) >= 0.5) for g in segs]


def object_scores(frames: list[tuple[list[Segment], np.ndarray]], hit: float = 0.3, min_object_px: int = 20) -> dict:
    """Object recall, segment precision and their F1 over (segments, mask) pairs, without the reasons."""
    n_obj = n_found = n_seg = n_on = 0
    for segs, mask in frames:
        lab = label_image(segs, mask.shape)
        for _, obj in mask_objects(mask, min_object_px):
            n_obj += 1
            n_found += _hits(lab, obj, hit)[0]
        n_seg += len(segs)
        n_on += sum(_on_objects(segs, mask))
    r, p = n_found / max(n_obj, 1), n_on / max(n_seg, 1)
    return {"recall": round(r, 4), "precision": round(p, 4), "f1": round(2 * r * p / max(r + p, 1e-9), 4),
            "objects": n_obj, "segments": n_seg}


def diagnose(image: np.ndarray, mask: np.ndarray, params: SegmentationParams | None, segments: list[Segment] | None = None,
             hit: float = 0.3, min_object_px: int = 20) -> dict:
    """Objects, found or missed (with the reason), and segments on or off objects, for one frame.
    With params None (segments from another segmenter, given) a miss is "merged" or "not found": the
    other reasons are the peak rule's."""
    segs = PeakSegmenter(params)(image) if segments is None else segments
    lab = label_image(segs, mask.shape)
    objs = mask_objects(mask, min_object_px)
    on_objects = _on_objects(segs, mask)
    out = {"objects": [], "segments": len(segs), "segments_on_objects": int(sum(on_objects))}
    relaxed = leaky = None
    for c, obj in objs:
        found, off = _hits(lab, obj, hit)
        reason = None
        if not found:
            if off >= 0.3:
                reason = "merged"
            elif params is None:
                reason = "not found"
            else:
                if leaky is None:        # the diagnostic re-runs, only for frames that miss something
                    leaky = label_image(PeakSegmenter(replace(params, max_seg=10**9))(image), mask.shape)
                    small = PeakSegmenter(replace(params, min_seg=1))(image)
                    relaxed = (label_image(small, mask.shape), np.array([g.n_px for g in small]))
                big = [k for k in np.unique(leaky[obj]) if k and np.sum(leaky == k) > params.max_seg]
                rl, sizes = relaxed
                pieces = [k for k in np.unique(rl[obj]) if k and np.mean(obj[rl == k]) >= hit]
                if big:
                    reason = "leaked"
                elif len(pieces) == 1:
                    reason = "under MinSegSize"
                elif len(pieces) > 1:
                    reason = "split" if sizes[np.asarray(pieces) - 1].sum() >= params.min_seg else "under MinSegSize"
                else:
                    reason = "too dim"
        out["objects"].append({"class": c, "px": int(obj.sum()), "found": found, "reason": reason})
    return out


def summarise(frames: list[dict], class_names: dict[int, str]) -> dict:
    """Recall and precision overall and per class, and the reasons for the misses, per class."""
    per: dict[str, dict] = {}
    n_seg = sum(f["segments"] for f in frames)
    n_ok = sum(f["segments_on_objects"] for f in frames)
    for f in frames:
        for o in f["objects"]:
            d = per.setdefault(class_names.get(o["class"], str(o["class"])), {"objects": 0, "found": 0, "missed": {}})
            d["objects"] += 1
            d["found"] += o["found"]
            if o["reason"]:
                d["missed"][o["reason"]] = d["missed"].get(o["reason"], 0) + 1
    n_obj = sum(d["objects"] for d in per.values())
    return {"objects": n_obj, "object_recall": round(sum(d["found"] for d in per.values()) / max(n_obj, 1), 3),
            "segments": n_seg, "segment_precision": round(n_ok / max(n_seg, 1), 3),
            "per_class": {k: {"objects": d["objects"], "recall": round(d["found"] / d["objects"], 3), "missed": d["missed"]}
                          for k, d in sorted(per.items())}}
