"""Playback clock: which frame to show at a wall-clock instant, at a speed, skipping when behind.

Qt-free so that the CLI, tests and the live pipeline share it; the window drives it from a timer.
"""

from __future__ import annotations

import time

import numpy as np

SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0)


class PlaybackClock:
    def __init__(self, timestamps_ns: np.ndarray, speed: float = 1.0):
        self.t = np.asarray(timestamps_ns, dtype=np.int64)
        self.speed = speed
        self.playing = False
        self._wall0 = 0.0
        self._t0 = 0
        self.shown = 0
        self.skipped = 0
        self._last = -1

    def start(self, index: int, now: float | None = None) -> None:
        self.playing = True
        self._wall0 = time.monotonic() if now is None else now
        self._t0 = int(self.t[index]) if self.t.size else 0
        self._last = index
        self.shown = 0
        self.skipped = 0

    def stop(self) -> None:
        self.playing = False

    def set_speed(self, speed: float, index: int, now: float | None = None) -> None:
        self.speed = float(speed)
        if self.playing:
            self.start(index, now)

    def frame_due(self, now: float | None = None) -> int:
        """The frame whose time has come (never going back); counts frames passed over."""
        now = time.monotonic() if now is None else now
        t_media = self._t0 + int((now - self._wall0) * 1e9 * self.speed)
        i = int(np.searchsorted(self.t, t_media, side="right") - 1)
        i = max(min(i, self.t.size - 1), self._last)
        if i != self._last:
            self.skipped += max(i - self._last - 1, 0)
            self.shown += 1
            self._last = i
        return i

    @property
    def at_end(self) -> bool:
        return self._last >= self.t.size - 1

    def interval_ms(self) -> float:
        """Timer period: half the frame interval at this speed (so no due frame waits a whole period)."""
        if self.t.size < 2:
            return 50.0
        dt = float(np.median(np.diff(self.t[: min(self.t.size, 200)]))) * 1e-6
        return max(dt / self.speed / 2, 2.0)
