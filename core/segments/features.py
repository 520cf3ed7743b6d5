"""Segment description (section 3.3): the 2D and 10D feature sets.

Geometry is measured in the Cartesian fan, in units of one range bin (pixels of a fan image at the
sonar's range resolution, as the paper's tool measured them): width and height are the two
eigenvalues of the pixel-position covariance (from its SVD; width the smaller, as in the published
data), area by Green's theorem on the contour (OpenCV), convex hull area, perimeter, pixel count, and
the mean and standard deviation of the recorded intensity.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..sonar.frame import PolarFrame
from .outline import outline
from .segmenter import Segment

FEATURES_10D = ["width", "height", "inertia_ratio", "std_intensity", "mean_intensity", "area", "hull_area",
                "convexity", "perimeter", "pixel_count"]
FEATURES_2D = ["width", "height"]
HEAVY_TAILED = {"width", "height", "std_intensity", "area", "hull_area", "perimeter", "pixel_count"}
HU = [f"hu{i}" for i in range(1, 8)]
# 'best': the paper's 10D set, log-scaled heavy tails and class weights (see classifier.py); adding the Hu
# moments did not help on ARACATI (91.2% vs 92.3% over 5 splits), so they stay out.
FEATURE_SETS = {"2d": FEATURES_2D, "10d": FEATURES_10D, "best": FEATURES_10D, "10d+hu": FEATURES_10D + HU}


def _range_unit(frame: PolarFrame) -> float:
    return float(np.mean(np.diff(frame.ranges))) if frame.n_bins > 1 else 1.0


def _contour_features(frame: PolarFrame, seg: Segment, unit: float, sin_t, cos_t, keep=None) -> tuple[float, ...]:
    """(area, perimeter, hull area, 7 Hu moments) of the segment's outline (outline.py), measured in the fan."""
    b0, _, m0, _ = seg.bbox
    mask = seg.mask_patch()
    cnt = outline(mask, seg.bridge)
    if keep is not None:
        keep.append((mask, cnt))
    rb = frame.ranges[cnt[:, 0] + b0] / unit
    mb = cnt[:, 1] + m0
    cxy = np.stack([rb * sin_t[mb], -rb * cos_t[mb]], 1).astype(np.float32)
    if len(cxy) < 3:
        return (0.0, float(cv2.arcLength(cxy, True)) if len(cxy) > 1 else 0.0, 0.0) + (0.0,) * 7
    area = float(cv2.contourArea(cxy))
    hull = float(cv2.contourArea(cv2.convexHull(cxy)))   # hull(contour) = hull(region)
    hu = cv2.HuMoments(cv2.moments(cxy)).ravel()
    return (area, float(cv2.arcLength(cxy, True)), hull) + tuple(float(v) for v in hu)


def describe_all(frame: PolarFrame, segs: list[Segment], shapes: list | None = None) -> list[dict[str, float]]:
    """Features of every segment of one frame; the pixel statistics for all segments at once. Each segment's
    (mask patch, outline in patch coordinates) is appended to `shapes` when given, for drawing."""
    if not segs:
        return []
    unit = _range_unit(frame)
    sin_t, cos_t = np.sin(frame.bearings), np.cos(frame.bearings)
    n = np.array([s.n_px for s in segs])
    sid = np.repeat(np.arange(len(segs)), n)
    bins = np.concatenate([s.bins for s in segs])
    beams = np.concatenate([s.beams for s in segs])
    r = frame.ranges[bins] / unit
    x, y = r * sin_t[beams], -r * cos_t[beams]
    v = frame.intensity[bins, beams].astype(np.float64)
    K = len(segs)

    def total(w):
        return np.bincount(sid, w, K)

    mx, my = total(x) / n, total(y) / n
    dx, dy = x - mx[sid], y - my[sid]                   # centred first: no cancellation in the covariance
    dof = np.maximum(n - 1, 1)
    a, b, c = total(dx * dx) / dof, total(dx * dy) / dof, total(dy * dy) / dof
    half_tr, disc = (a + c) / 2, np.sqrt(((a - c) / 2) ** 2 + b * b)
    height, width = half_tr + disc, np.maximum(half_tr - disc, 0.0)   # eigenvalues (= singular values)
    mean_v = total(v) / n
    dv = v - mean_v[sid]
    std_v = np.where(n > 1, np.sqrt(total(dv * dv) / dof), 0.0)
    mean_r = total(frame.ranges[bins]) / n
    mean_t = total(frame.bearings[beams]) / n
    out = []
    for k, seg in enumerate(segs):
        area, perim, hull, *hu = _contour_features(frame, seg, unit, sin_t, cos_t, shapes)
        h, w = float(height[k]), float(width[k])
        d = {"width": w, "height": h, "inertia_ratio": w / h if h > 0 else 0.0,
             "std_intensity": float(std_v[k]), "mean_intensity": float(mean_v[k]),
             "area": area, "hull_area": hull, "convexity": area / hull if hull > 0 else 0.0, "perimeter": perim,
             "pixel_count": float(n[k]), "bridge": float(seg.bridge), "range": float(mean_r[k]), "bearing": float(mean_t[k])}
        d.update({f"hu{i + 1}": hv for i, hv in enumerate(hu)})
        out.append(d)
    return out


def describe(frame: PolarFrame, seg: Segment) -> dict[str, float]:
    return describe_all(frame, [seg])[0]


def feature_matrix(rows: list[dict] | dict[str, np.ndarray], names: list[str]) -> np.ndarray:
    if isinstance(rows, dict):
        return np.stack([np.asarray(rows[n], float) for n in names], 1)
    return np.array([[r[n] for n in names] for r in rows], dtype=np.float64).reshape(-1, len(names))
