"""Sonar geometry, stated once for the whole product.

Frames and signs
- World: local NED (x north, y east, z down), metres.
- Vehicle: x forward, y starboard, z down; pose = position in world + roll/pitch/yaw (ZYX).
- Sonar: x forward along the boresight, y starboard, z down.
- A return at (X, Y, Z) in the sonar frame is imaged at range r = |p| and bearing
  theta = atan2(Y, X) (positive to starboard); its elevation phi = atan2(Z, sqrt(X^2+Y^2))
  (positive down) is lost by the sonar (Fig. 3 of the active-labelling paper).

Fan image: apex at the bottom centre, forward up, starboard right, square pixels.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import cv2
import numpy as np

from .frame import Mounting
from .nav import Pose


def sonar_to_polar(xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(..., 3) points in the sonar frame -> (r, theta, phi)."""
    xyz = np.asarray(xyz, dtype=np.float64)
    x, y, z = xyz[..., 0], xyz[..., 1], xyz[..., 2]
    horiz = np.hypot(x, y)
    return np.sqrt(horiz**2 + z**2), np.arctan2(y, x), np.arctan2(z, horiz)


def polar_to_sonar(r, theta, phi=0.0) -> np.ndarray:
    """(r, theta, phi) -> (..., 3) points in the sonar frame; phi = 0 puts a point in the imaging plane."""
    r, theta, phi = np.broadcast_arrays(np.asarray(r, float), np.asarray(theta, float), np.asarray(phi, float))
    c = np.cos(phi)
    return np.stack([r * c * np.cos(theta), r * c * np.sin(theta), r * np.sin(phi)], axis=-1)


def sonar_to_world(xyz_sonar: np.ndarray, pose: Pose, mounting: Mounting) -> np.ndarray:
    """Points in the sonar frame -> world NED, through the mounting and the vehicle pose."""
    T = pose.matrix() @ mounting.matrix()
    p = np.asarray(xyz_sonar, dtype=np.float64)
    return p @ T[:3, :3].T + T[:3, 3]


def world_to_sonar(xyz_world: np.ndarray, pose: Pose, mounting: Mounting) -> np.ndarray:
    """Inverse of sonar_to_world."""
    T = np.linalg.inv(pose.matrix() @ mounting.matrix())
    p = np.asarray(xyz_world, dtype=np.float64)
    return p @ T[:3, :3].T + T[:3, 3]


def _fractional_index(values: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Fractional index of values on a monotonic (possibly non-uniform) axis; NaN outside it."""
    n = axis.size
    if n == 1:
        half = 0.5
        out = np.where(np.abs(values - axis[0]) <= half, 0.0, np.nan)
        return out
    idx = np.interp(values, axis, np.arange(n, dtype=np.float64))
    lo = axis[0] - (axis[1] - axis[0]) / 2
    hi = axis[-1] + (axis[-1] - axis[-2]) / 2
    idx[(values < lo) | (values > hi)] = np.nan
    return idx


@dataclass(frozen=True, eq=False)
class FanGeometry:
    """Maps a polar frame (bins x beams) onto a Cartesian fan image of width x height pixels.

    The cv2.remap lookup table is built once per (axes, size) and reused for every frame of
    that geometry; build it for the size the display shows, never larger.
    """

    bearings: np.ndarray
    ranges: np.ndarray
    width: int
    height: int
    resolution: float          # metres per pixel
    y_min: float               # starboard coordinate of the left edge of pixel column 0
    x_max: float               # forward coordinate of the top edge of pixel row 0
    _maps: tuple = field(default=None, repr=False)

    @classmethod
    def fit(cls, bearings: np.ndarray, ranges: np.ndarray, max_pixels: int = 1_500_000,
            width: int | None = None, height: int | None = None) -> "FanGeometry":
        """The fan of these axes scaled to at most max_pixels, or to fit inside width x height."""
        bearings = np.asarray(bearings, dtype=np.float64)
        ranges = np.asarray(ranges, dtype=np.float64)
        r_lo = max(ranges[0] - (ranges[1] - ranges[0]) / 2 if ranges.size > 1 else ranges[0], 0.0)
        r_hi = ranges[-1] + ((ranges[-1] - ranges[-2]) / 2 if ranges.size > 1 else 0.0)
        dth = (bearings[-1] - bearings[0]) / max(bearings.size - 1, 1) / 2
        th = np.linspace(bearings[0] - dth, bearings[-1] + dth, 181)
        th = np.append(th, 0.0) if th[0] < 0 < th[-1] else th
        xs = np.concatenate([r_lo * np.cos(th), r_hi * np.cos(th)])
        ys = np.concatenate([r_lo * np.sin(th), r_hi * np.sin(th)])
        ext_y, ext_x = ys.max() - ys.min(), xs.max() - xs.min()
        if width and height:
            res = max(ext_y / width, ext_x / height)
        else:
            res = np.sqrt(ext_y * ext_x / max_pixels)
        w = max(int(np.ceil(ext_y / res)), 1)
        h = max(int(np.ceil(ext_x / res)), 1)
        if not (width and height):
            while w * h > max_pixels:
                res *= 1.002
                w, h = max(int(np.ceil(ext_y / res)), 1), max(int(np.ceil(ext_x / res)), 1)
        return cls(bearings, ranges, w, h, float(res), float(ys.min()), float(xs.max()))

    # --- pixel <-> sonar -------------------------------------------------------------
    def pixel_to_xy(self, u, v) -> tuple[np.ndarray, np.ndarray]:
        """Pixel (column u, row v; centres at integers) -> (forward x, starboard y) in metres."""
        y = self.y_min + (np.asarray(u, float) + 0.5) * self.resolution
        x = self.x_max - (np.asarray(v, float) + 0.5) * self.resolution
        return x, y

    def xy_to_pixel(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        u = (np.asarray(y, float) - self.y_min) / self.resolution - 0.5
        v = (self.x_max - np.asarray(x, float)) / self.resolution - 0.5
        return u, v

    def pixel_to_polar(self, u, v) -> tuple[np.ndarray, np.ndarray]:
        """A click on the fan -> (range m, bearing rad)."""
        x, y = self.pixel_to_xy(u, v)
        return np.hypot(x, y), np.arctan2(y, x)

    def polar_to_pixel(self, r, theta) -> tuple[np.ndarray, np.ndarray]:
        r, theta = np.asarray(r, float), np.asarray(theta, float)
        return self.xy_to_pixel(r * np.cos(theta), r * np.sin(theta))

    def polar_to_index(self, r, theta) -> tuple[np.ndarray, np.ndarray]:
        """(range, bearing) -> fractional (bin, beam) indices on this frame's axes; NaN outside."""
        return (_fractional_index(np.atleast_1d(np.asarray(r, float)), self.ranges),
                _fractional_index(np.atleast_1d(np.asarray(theta, float)), self.bearings))

    def index_to_polar(self, bin_idx, beam_idx) -> tuple[np.ndarray, np.ndarray]:
        nb, nm = self.ranges.size, self.bearings.size
        r = np.interp(bin_idx, np.arange(nb), self.ranges)
        th = np.interp(beam_idx, np.arange(nm), self.bearings)
        return r, th

    # --- the lookup table -----------------------------------------------------------
    def maps(self) -> tuple[np.ndarray, np.ndarray]:
        """Fixed-point cv2 maps (built lazily, cached on the instance)."""
        if self._maps is None:
            u, v = np.meshgrid(np.arange(self.width), np.arange(self.height))
            r, th = self.pixel_to_polar(u, v)
            map_bin = _fractional_index(r.ravel(), self.ranges).reshape(r.shape)
            map_beam = _fractional_index(th.ravel(), self.bearings).reshape(th.shape)
            outside = np.isnan(map_bin) | np.isnan(map_beam)
            map_bin[outside] = -10.0
            map_beam[outside] = -10.0
            m1, m2 = cv2.convertMaps(map_beam.astype(np.float32), map_bin.astype(np.float32), cv2.CV_16SC2)
            valid = ~outside
            # horizontal bands cropped to the wedge: about a third of the bounding box is outside the fan
            bands = []
            edges = np.linspace(0, self.height, min(24, self.height) + 1).astype(int)
            for v0, v1 in zip(edges[:-1], edges[1:]):
                cols = np.flatnonzero(valid[v0:v1].any(0))
                if cols.size:
                    u0, u1 = int(cols[0]), int(cols[-1]) + 1
                    bands.append((v0, v1, u0, u1, np.ascontiguousarray(m1[v0:v1, u0:u1]),
                                  np.ascontiguousarray(m2[v0:v1, u0:u1])))
            object.__setattr__(self, "_maps", (m1, m2, valid, bands))
        return self._maps[0], self._maps[1]

    @property
    def valid_mask(self) -> np.ndarray:
        """True where a fan pixel lies inside the imaged wedge."""
        self.maps()
        return self._maps[2]

    def remap(self, polar: np.ndarray, interpolation: int = cv2.INTER_LINEAR, out: np.ndarray | None = None) -> np.ndarray:
        """Polar (bins x beams) -> fan image (height x width), same dtype; 0 outside the wedge.

        Only the bands of the bounding box that hold the wedge are remapped (exactly the same
        result as one full cv2.remap, about a third less work)."""
        self.maps()
        src = polar if polar.dtype != np.float64 else polar.astype(np.float32)
        if out is None:
            out = np.zeros((self.height, self.width), src.dtype)
        for v0, v1, u0, u1, a, b in self._maps[3]:
            cv2.remap(src, a, b, interpolation, dst=out[v0:v1, u0:u1], borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        return out

    def remap_labels(self, polar_labels: np.ndarray) -> np.ndarray:
        """Nearest-neighbour remap for integer label images (masks, segment ids)."""
        return self.remap(polar_labels, cv2.INTER_NEAREST)


@lru_cache(maxsize=16)
def _cached(b_key: bytes, r_key: bytes, max_pixels: int, width: int, height: int) -> FanGeometry:
    b = np.frombuffer(b_key, dtype=np.float64)
    r = np.frombuffer(r_key, dtype=np.float64)
    return FanGeometry.fit(b, r, max_pixels, width or None, height or None)


def fan_geometry_for(bearings: np.ndarray, ranges: np.ndarray, max_pixels: int = 1_500_000,
                     width: int = 0, height: int = 0) -> FanGeometry:
    """A shared FanGeometry per axes and size, so a dive of one geometry builds its table once."""
    return _cached(np.ascontiguousarray(bearings, np.float64).tobytes(),
                   np.ascontiguousarray(ranges, np.float64).tobytes(), int(max_pixels), int(width), int(height))
