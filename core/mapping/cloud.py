"""Profiling-multibeam frames + navigation -> the field's point cloud (Sec. III-A of the semantic-landmarks
paper). A downward multibeam's pencil beams (1 deg along track) each see the bed at one range: per beam
the bottom is the intensity peak, refined to a fraction of a bin by the centroid of the bins around it,
kept when it stands out of the beam's background. Each detection is a point in the imaging plane
(elevation 0), put in the world through the mounting and the vehicle pose at the ping's time."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import Cancelled, InputError
from ..sonar.rotation import rpy_to_matrices

Progress = Callable[[int, int], bool | None]


@dataclass
class FieldCloud:
    """Points of the field in the world (NED, m) with the ping that made each."""

    xyz: np.ndarray          # (N, 3) float64
    frame: np.ndarray        # (N,) int32 frame index
    beam: np.ndarray         # (N,) int16

    def __len__(self) -> int:
        return int(self.xyz.shape[0])

    def subset(self, mask: np.ndarray) -> "FieldCloud":
        return FieldCloud(self.xyz[mask], self.frame[mask], self.beam[mask])

    @property
    def nbytes_float32(self) -> int:
        """The raw cloud's size as a point file stores it (3 x float32 a point)."""
        return int(len(self) * 12)


def bottom_detect(intensity: np.ndarray, ranges: np.ndarray, min_snr_db: float = 15.0, half: int = 4) -> np.ndarray:
    """Per beam (columns of a bins x beams frame) the range of the bottom, NaN where no return stands
    `min_snr_db` above the beam's median (water column and noise)."""
    a = intensity.astype(np.float32)
    nb, nm = a.shape
    k = a.argmax(0)
    peak = a[k, np.arange(nm)]
    bg = np.median(a, axis=0) + 1e-3
    ok = 10 * np.log10(np.maximum(peak, 1e-3) / bg) >= min_snr_db
    idx = np.clip(k[None, :] + np.arange(-half, half + 1)[:, None], 0, nb - 1)
    w = np.maximum(np.take_along_axis(a, idx, 0) - bg[None, :], 0)
    frac = (w * idx).sum(0) / np.maximum(w.sum(0), 1e-6)
    r = np.interp(frac, np.arange(nb), ranges)
    return np.where(ok, r, np.nan)


def sonar_rotations(session, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R (n, 3, 3), o (n, 3)) of the sonar in the world at the given frames: nav (x) mounting."""
    t = session.frames.timestamps[idx]
    xyz, rpy = session.nav.interpolate(t)
    Rv = rpy_to_matrices(rpy)
    Tm = session.mounting.matrix()
    R = Rv @ Tm[:3, :3]
    o = xyz + Rv @ Tm[:3, 3]
    return R, o


def check_profiler(session) -> None:
    """Field mapping needs a downward multibeam with navigation: else a one-line reason."""
    name = session.store.path.name
    if len(session) == 0:
        raise InputError(f"{name}: has no frames to map")
    if session.spec.kind != "profiler":
        raise InputError(f"{name}: recorded by a forward-looking imaging sonar ({session.spec.model}); field mapping "
                         "needs a downward profiling multibeam session")
    if len(session.nav) < 2:
        raise InputError(f"{name}: has no navigation; the field cannot be put together without vehicle poses")


def field_cloud(session, frames: np.ndarray | None = None, min_snr_db: float = 15.0, progress: Progress | None = None,
                batch: int = 200) -> FieldCloud:
    """The point cloud of the given frames (default all). Cancel through progress -> Cancelled (nothing kept)."""
    check_profiler(session)
    idx = np.arange(len(session)) if frames is None else np.asarray(frames, np.int64)
    pts, fr, bm = [], [], []
    for s0 in range(0, idx.size, batch):
        chunk = idx[s0:s0 + batch]
        R, o = sonar_rotations(session, chunk)
        for j, i in enumerate(chunk):
            f = session.frames[int(i)]
            r = bottom_detect(f.intensity, f.ranges, min_snr_db)
            ok = np.isfinite(r)
            if not ok.any():
                continue
            th = f.bearings[ok]
            p = np.stack([r[ok] * np.cos(th), r[ok] * np.sin(th), np.zeros(th.size)], 1)
            pts.append(p @ R[j].T + o[j])
            fr.append(np.full(th.size, i, np.int32))
            bm.append(np.nonzero(ok)[0].astype(np.int16))
        if progress is not None and progress(min(s0 + batch, idx.size), idx.size) is False:
            raise Cancelled(f"field cloud cancelled after {min(s0 + batch, idx.size)} of {idx.size} pings")
    if not pts:
        raise InputError(f"{session.store.path.name}: no bottom returns in the chosen frames")
    return FieldCloud(np.vstack(pts), np.concatenate(fr), np.concatenate(bm))
