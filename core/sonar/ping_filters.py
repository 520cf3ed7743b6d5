"""Display filters over consecutive pings, as vendor viewers offer them: frame averaging (speckle down,
static returns kept) and persistence (a decaying maximum: a moving target leaves a trail). Stateless over
a window of the pings before the one shown, so scrubbing back shows exactly what playback showed, and the
result keeps the recorded dtype so the display's lookup tables still apply. Pings of another geometry
(a range change mid-dive) end the window."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .frame import PolarFrame

MODES = ("none", "average", "persistence")


@dataclass(frozen=True)
class PingFilter:
    mode: str = "none"
    n: int = 4                 # pings in the window (the one shown and n-1 before it)
    decay: float = 0.7         # persistence: weight of a ping k steps back is decay**k

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f"ping filter {self.mode!r}: one of {', '.join(MODES)}")
        if not 1 <= self.n <= 32:
            raise ValueError("a ping filter window is 1-32 pings")

    @property
    def active(self) -> bool:
        return self.mode != "none" and self.n > 1

    def window(self, frames, idx: int) -> list[PolarFrame]:
        """The shown ping and up to n-1 before it with the same geometry (newest first)."""
        cur = frames[idx]
        out = [cur]
        for k in range(idx - 1, max(idx - self.n, -1), -1):
            f = frames[k]
            if f.intensity.shape != cur.intensity.shape or not np.array_equal(f.ranges, cur.ranges):
                break
            out.append(f)
        return out

    def apply(self, window: list[PolarFrame]) -> np.ndarray:
        cur = window[0].intensity
        if not self.active or len(window) == 1:
            return cur
        stack = np.stack([f.intensity for f in window]).astype(np.float32)
        if self.mode == "average":
            out = stack.mean(axis=0)
        else:
            w = self.decay ** np.arange(len(window), dtype=np.float32)
            out = (stack * w[:, None, None]).max(axis=0)
        if cur.dtype.kind in "ui":
            info = np.iinfo(cur.dtype)
            return np.clip(np.rint(out), info.min, info.max).astype(cur.dtype)
        return out.astype(cur.dtype)
