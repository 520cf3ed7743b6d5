"""Image enhancement (section 3.1): the insonification pattern of a sonar, estimated by averaging many
frames, removes the constant brightness effects (transducer sensitivity, beam overlap, range gain).

Robust average: per pixel, the median over a sample of frames after masking each frame's strong returns
(objects would otherwise leak into the pattern). Applied as a gain: I' = I * mean(P) / P.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class InsonificationPattern:
    pattern: np.ndarray      # (bins, beams) float32
    n_frames: int

    @classmethod
    def estimate(cls, frames, max_frames: int = 400, strong_pct: float = 98.0) -> "InsonificationPattern":
        """frames: an iterable of PolarFrames of one geometry (subsampled evenly up to max_frames)."""
        stack = []
        for f in frames:
            a = f.intensity.astype(np.float32)
            a[a > np.percentile(a, strong_pct)] = np.nan
            stack.append(a)
            if len(stack) >= max_frames:
                break
        if not stack:
            raise ValueError("no frames to estimate the insonification pattern from")
        with np.errstate(all="ignore"):
            import warnings
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)   # pixels strong in every frame: filled below
                p = np.nanmedian(np.stack(stack), axis=0)
        p = np.where(np.isfinite(p), p, np.nanmean(p) if np.isfinite(np.nanmean(p)) else 1.0)
        from scipy.ndimage import uniform_filter
        p = uniform_filter(p, size=(5, 1))                 # a pattern is smooth along range
        return cls(np.maximum(p, 1e-3).astype(np.float32), len(stack))

    def apply(self, intensity: np.ndarray) -> np.ndarray:
        """Normalised frame, float32 (same scale as the input on average)."""
        if intensity.shape != self.pattern.shape:
            raise ValueError(f"frame {intensity.shape} and insonification pattern {self.pattern.shape} differ")
        gain = self.__dict__.get("_gain")
        if gain is None:                       # computed once: applying is one multiply per frame
            gain = self.__dict__["_gain"] = (float(self.pattern.mean()) / self.pattern).astype(np.float32)
        return np.multiply(intensity, gain, dtype=np.float32)

    # --- storage in the session ------------------------------------------------------------
    def save(self, session, geom_id: int) -> None:
        session.save_insonification(geom_id, self.n_frames, self.pattern)

    @classmethod
    def load(cls, session, geom_id: int) -> "InsonificationPattern | None":
        got = session.insonification(geom_id)
        return None if got is None else cls(got[1], got[0])
