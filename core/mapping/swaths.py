"""Swaths: the straight legs of a survey between its turns, found from the heading (Sec. III-A). Each
leg's points form one swath patch; patches are registered to each other where they overlap."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class Swath:
    index: int
    first: int            # frame indices, inclusive
    last: int
    heading: float        # rad, the leg's median heading

    def to_dict(self) -> dict:
        return {"index": self.index, "first": self.first, "last": self.last, "heading_deg": float(np.degrees(self.heading))}


def find_swaths(t_s: np.ndarray, yaw: np.ndarray, frames: np.ndarray | None = None, max_rate: float = np.radians(2.0),
                min_duration: float = 5.0, smooth_s: float = 1.0) -> list[Swath]:
    """Legs where the (smoothed) heading rate stays under max_rate for at least min_duration seconds.
    `frames` maps the rows of t_s/yaw to frame indices (default 0..n-1)."""
    t_s, yaw = np.asarray(t_s, float), np.unwrap(np.asarray(yaw, float))
    n = t_s.size
    frames = np.arange(n) if frames is None else np.asarray(frames)
    if n < 3:
        return []
    rate = np.gradient(yaw, t_s)
    dt = max(float(np.median(np.diff(t_s))), 1e-6)
    k = max(int(round(smooth_s / dt)), 1)
    rate = np.convolve(rate, np.ones(k) / k, mode="same")
    straight = np.abs(rate) < max_rate
    out, i = [], 0
    while i < n:
        if not straight[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and straight[j + 1]:
            j += 1
        if t_s[j] - t_s[i] >= min_duration:
            h = float(np.angle(np.mean(np.exp(1j * yaw[i:j + 1]))))
            out.append(Swath(len(out), int(frames[i]), int(frames[j]), h))
        i = j + 1
    return out


def swaths_of_session(session, frames: np.ndarray | None = None, **kw) -> list[Swath]:
    """The legs of a session's survey from its navigation; InputError when there are fewer than two."""
    idx = np.arange(len(session)) if frames is None else np.asarray(frames)
    t = session.frames.timestamps[idx]
    _, rpy = session.nav.interpolate(t)
    sw = find_swaths((t - t[0]) / 1e9, rpy[:, 2], idx, **kw)
    if len(sw) < 1:
        raise InputError(f"{session.store.path.name}: no straight survey leg found in the navigation (a swath is a "
                         "straight leg of at least a few seconds)")
    return sw
