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
from .segmenter import Segment

FEATURES_10D = ["width", "height", "inertia_ratio", "std_intensity", "mean_intensity", "area", "hull_area",
                "convexity", "perimeter", "pixel_count"]
FEATURES_2D = ["width", "height"]
HEAVY_TAILED = {"width", "height", "std_intensity", "area", "hull_area", "perimeter", "pixel_count"}
HU = [f"hu{i}" for i in range(1, 8)]
# 'best': the paper's 10D set, log-scaled heavy tails and class weights (see classifier.py); adding the Hu
# moments did not help on ARACATI (91.2% vs 92.3% over 5 splits), so they stay out.
FEATURE_SETS = {"2d": FEATURES_2D, "10d": FEATURES_10D, "best": FEATURES_10D, "10d+hu": FEATURES_10D + HU}


def _to_xy(frame: PolarFrame, bins: np.ndarray, beams: np.ndarray, unit: float) -> np.ndarray:
    """Integer (bin, beam) -> Cartesian position in range-bin units (image-like axes: x right, y down)."""
    r = frame.ranges[bins] / unit
    th = frame.bearings[beams]
    return np.stack([r * np.sin(th), -r * np.cos(th)], 1)


def describe(frame: PolarFrame, seg: Segment) -> dict[str, float]:
    unit = float(np.mean(np.diff(frame.ranges))) if frame.n_bins > 1 else 1.0
    pts = _to_xy(frame, seg.bins, seg.beams, unit)
    vals = frame.intensity[seg.bins, seg.beams].astype(np.float64)
    c = pts - pts.mean(0)
    cov = c.T @ c / max(len(pts) - 1, 1)
    ev = np.linalg.svd(cov, compute_uv=False)            # descending
    height, width = float(ev[0]), float(ev[1])
    b0, _, m0, _ = seg.bbox
    patch = np.pad(seg.mask_patch().astype(np.uint8), 1)
    contours, _ = cv2.findContours(patch, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    cnt = max(contours, key=len)[:, 0, :]                # (K, 2) as (col, row) of the padded patch
    cxy = _to_xy(frame, cnt[:, 1] - 1 + b0, cnt[:, 0] - 1 + m0, unit).astype(np.float32)
    area = float(cv2.contourArea(cxy))
    perim = float(cv2.arcLength(cxy, True)) if len(cxy) > 1 else 0.0
    hull = float(cv2.contourArea(cv2.convexHull(cxy))) if len(cxy) >= 3 else 0.0   # hull(contour) = hull(region)
    hu = cv2.HuMoments(cv2.moments(cxy)).ravel() if len(cxy) >= 3 else np.zeros(7)
    d = {"width": width, "height": height, "inertia_ratio": width / height if height > 0 else 0.0,
         "std_intensity": float(vals.std(ddof=1)) if vals.size > 1 else 0.0, "mean_intensity": float(vals.mean()),
         "area": area, "hull_area": hull, "convexity": area / hull if hull > 0 else 0.0, "perimeter": perim,
         "pixel_count": float(seg.n_px),
         "range": float(frame.ranges[seg.bins].mean()), "bearing": float(frame.bearings[seg.beams].mean())}
    for i, v in enumerate(hu):
        d[f"hu{i + 1}"] = float(v)
    return d


def feature_matrix(rows: list[dict] | dict[str, np.ndarray], names: list[str]) -> np.ndarray:
    if isinstance(rows, dict):
        return np.stack([np.asarray(rows[n], float) for n in names], 1)
    return np.array([[r[n] for n in names] for r in rows], dtype=np.float64).reshape(-1, len(names))
