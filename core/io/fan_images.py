"""Cartesian fan images (the form most public FLS datasets use) -> polar frames.

The fan geometry (apex, minimum and maximum range in pixels, angular span) is detected from the
valid-data wedge of the image itself (pixels outside the fan are 0), or given. Frames are then
resampled to range x beam (the inverse of the display remap), masks with nearest neighbour, so every
pipeline sees one kind of frame.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np

from .errors import FrameSkip


# A fan image carries no scale. Without the user's range, 1 cm a pixel keeps the pipelines running, and
# every report and view says the range is assumed (FanSpec.range_known, SonarSpec range_assumed).
ASSUMED_METRES_PER_PX = 0.01
ASSUMED_RANGE_WARNING = ("no range given: 1 cm per pixel assumed, so ranges and sizes are not real metres; "
                         "re-import with --fan-range M (or set the range in the Frame panel)")


@dataclass(frozen=True)
class FanSpec:
    """Where the fan lies in the image: apex (u, v) in pixels (v down), radii in pixels, bearings in rad."""

    apex_u: float
    apex_v: float
    r_min_px: float
    r_max_px: float
    theta_min: float
    theta_max: float
    metres_per_px: float = ASSUMED_METRES_PER_PX
    aspect: float = 1.0        # horizontal / vertical pixel scale (datasets often resize fans unevenly)
    range_known: bool = False  # False: no range was given and metres_per_px is the assumed 1 cm a pixel

    @property
    def span(self) -> float:
        return self.theta_max - self.theta_min

    def pixel_to_polar(self, u, v) -> tuple[np.ndarray, np.ndarray]:
        """Image pixel (column u, row v, centres at integers) -> (range m, bearing rad): FanResampler's inverse."""
        x = (np.asarray(u, float) + 0.5 - self.apex_u) / self.aspect
        y = self.apex_v - (np.asarray(v, float) + 0.5)
        return np.hypot(x, y) * self.metres_per_px, np.arctan2(x, y)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "FanSpec":
        d = dict(d)
        d.setdefault("range_known", "metres_per_px" in d and d["metres_per_px"] != ASSUMED_METRES_PER_PX)
        return cls(**d)


def _edge_line(rows: np.ndarray, cols: np.ndarray) -> tuple[float, float]:
    """Robust fit col = a + b*row (two passes, dropping > 2 px residuals)."""
    keep = np.ones(rows.size, bool)
    a = b = 0.0
    for _ in range(3):
        if keep.sum() < 5:
            break
        b, a = np.polyfit(rows[keep], cols[keep], 1)
        res = np.abs(cols - (a + b * rows))
        keep = res < max(2.0, np.percentile(res, 80))
    return float(a), float(b)


def detect_fan(image_or_mask: np.ndarray, where: str = "image") -> FanSpec:
    """The fan wedge of an image whose outside is 0 (pass the max over several frames for robustness)."""
    valid = np.asarray(image_or_mask) > 0
    if valid.ndim == 3:
        valid = valid.any(-1)
    valid = cv2.morphologyEx(valid.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8)) > 0
    rows = np.flatnonzero(valid.any(1))
    if rows.size < 20 or valid.sum() < 500:
        raise FrameSkip(f"{where}: no fan wedge detected (the image has almost no non-zero pixels)")
    left = np.array([np.flatnonzero(valid[r])[0] for r in rows], float)
    right = np.array([np.flatnonzero(valid[r])[-1] for r in rows], float)
    width = right - left
    # the straight edges: rows where the wedge is neither at its arc nor at its tip
    lo, hi = rows[0], rows[-1]
    sel = (rows > lo + 0.25 * (hi - lo)) & (rows < lo + 0.85 * (hi - lo)) & (width > 3)
    if sel.sum() < 10:
        raise FrameSkip(f"{where}: no fan wedge detected (edges too short)")
    aL, bL = _edge_line(rows[sel].astype(float), left[sel])
    aR, bR = _edge_line(rows[sel].astype(float), right[sel] + 1.0)
    if abs(bL - bR) < 1e-3:
        raise FrameSkip(f"{where}: no fan wedge detected (edges are parallel)")
    v0 = (aR - aL) / (bL - bR)
    u0 = aL + bL * v0
    if v0 < hi - 5:   # the apex must be below (or at) the bottom of the wedge: the sonar looks up the image
        raise FrameSkip(f"{where}: no fan wedge detected (apex inside the image at row {v0:.0f})")
    # aspect: the far arc is a circle about the apex only if pixels are square; fit an ellipse centred
    # on the apex to the top boundary: its axes ratio is the horizontal/vertical scale ratio
    cols = np.flatnonzero(valid.any(0))
    top = np.array([np.flatnonzero(valid[:, c])[0] for c in cols], float)
    du, dv = cols + 0.5 - u0, v0 - top
    inner = np.abs(du) < 0.8 * np.abs(du).max()
    aspect = 1.0
    if inner.sum() > 10:
        p, *_ = np.linalg.lstsq(np.c_[du[inner] ** 2, dv[inner] ** 2], np.ones(inner.sum()), rcond=None)
        if p[0] > 0 and p[1] > 0:
            aspect = float(np.sqrt(p[1] / p[0]))
    # the lines run from the apex upwards: left edge u decreases as v decreases -> negative bearing
    th_l = float(np.arctan(-bL / aspect))
    th_r = float(np.arctan(-bR / aspect))
    th_min, th_max = min(th_l, th_r), max(th_l, th_r)
    vv, uu = np.nonzero(valid)
    d = np.hypot((uu + 0.5 - u0) / aspect, vv + 0.5 - v0)
    r_min, r_max = float(np.percentile(d, 0.05)), float(np.percentile(d, 99.95))
    if not (r_max > r_min > -1):
        raise FrameSkip(f"{where}: no fan wedge detected (bad radii)")
    return FanSpec(float(u0), float(v0), max(r_min, 0.0), r_max, th_min, th_max, aspect=aspect)


def with_user_geometry(fan: FanSpec, fov_deg: float | None, range_m: float | None) -> FanSpec:
    """Apply what the user knows: the true FOV fixes the aspect from the detected edges; the maximum
    range in metres fixes the scale."""
    d = fan.to_dict()
    if fov_deg:
        half = np.radians(fov_deg) / 2
        px_half = np.arctan(np.tan(fan.span / 2) * fan.aspect)     # apparent half-angle in pixels
        d["aspect"] = float(np.tan(px_half) / np.tan(half))
        c = (fan.theta_min + fan.theta_max) / 2
        d["theta_min"], d["theta_max"] = c - half, c + half
    if range_m:
        d["metres_per_px"] = float(range_m) / fan.r_max_px
        d["range_known"] = True
    return FanSpec(**d)


class FanResampler:
    """Fan image -> polar (bins x beams) with precomputed cv2 maps (the inverse of FanGeometry.remap)."""

    def __init__(self, fan: FanSpec, n_beams: int, n_bins: int | None = None):
        self.fan = fan
        n_bins = n_bins or max(int(round(fan.r_max_px - fan.r_min_px)), 2)
        dth = fan.span / n_beams
        self.bearings = fan.theta_min + dth * (np.arange(n_beams) + 0.5)
        dr = (fan.r_max_px - fan.r_min_px) / n_bins
        self.ranges_px = fan.r_min_px + dr * (np.arange(n_bins) + 0.5)
        self.ranges = self.ranges_px * fan.metres_per_px
        R, T = np.meshgrid(self.ranges_px, self.bearings, indexing="ij")
        self.map_u = (fan.apex_u + fan.aspect * R * np.sin(T) - 0.5).astype(np.float32)
        self.map_v = (fan.apex_v - R * np.cos(T) - 0.5).astype(np.float32)

    def __call__(self, image: np.ndarray, nearest: bool = False) -> np.ndarray:
        if image.ndim == 3:
            image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        interp = cv2.INTER_NEAREST if nearest else cv2.INTER_LINEAR
        return cv2.remap(image, self.map_u, self.map_v, interp, borderMode=cv2.BORDER_CONSTANT, borderValue=0)


def read_image(path: Path) -> np.ndarray:
    a = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if a is None:
        raise FrameSkip(f"{path}: not a readable image")
    if a.ndim == 3:
        a = cv2.cvtColor(a, cv2.COLOR_BGR2GRAY)
    if a.dtype not in (np.uint8, np.uint16):
        raise FrameSkip(f"{path}: unsupported pixel type {a.dtype}")
    return a


def fan_image_spec(model: str, fan: FanSpec, n_beams: int, ranges: np.ndarray, frame_rate: float | None = None):
    """The SonarSpec of pictures resampled to polar: what the picture tells (span, ranges, beams we chose)
    and, marked unknown, what it cannot (frequency, aperture, sound speed, the range scale when guessed)."""
    from ..sonar.frame import SonarSpec
    unknown = ("frequency_hz", "aperture_v", "sound_speed") + (("frame_rate",) if frame_rate is not None else ()) \
        + (() if fan.range_known else ("max_range",))
    extra = {"frame_rate": frame_rate} if frame_rate is not None else {}
    return SonarSpec(model=model, fov_h=float(fan.span), n_beams=n_beams, n_bins=int(len(ranges)),
                     max_range=float(ranges[-1]), min_range=float(ranges[0]), unknown=unknown, **extra)
