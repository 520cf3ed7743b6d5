"""Session methods for a dive being recorded as it arrives: pings and navigation appended together in
one short transaction each (WAL: a killed process loses at most the ping in flight), written on the
recorder's thread without events; the window announces them on its own thread (`announce_live`)."""

from __future__ import annotations

import numpy as np

from ..sonar.frame import PolarFrame


class LiveRecordingMixin:
    def record_live(self, frames: list[PolarFrame], nav: list[tuple[int, np.ndarray, np.ndarray, np.ndarray | None]]
                    ) -> int:
        """Append pings and nav samples (t_ns, xyz NED, rpy, cov 6x6 or None) in one transaction; no events."""
        with self.store.transaction() as c:
            if nav:
                c.executemany("INSERT OR REPLACE INTO nav VALUES (?,?,?,?,?,?,?,?)", [
                    (int(t), *map(float, xyz), *map(float, rpy), None if cov is None else np.asarray(cov, np.float64).tobytes())
                    for t, xyz, rpy, cov in nav])
            n = self.frames.append(frames) if frames else len(self.frames)
        if nav:
            self._nav = None
        return n

    def announce_live(self, n_frames: int, nav_changed: bool) -> None:
        """Tell the views what the recorder added (call on the thread that owns the views)."""
        if nav_changed:
            self._nav = None
            self.events.nav_changed.emit()
        self.events.frames_appended.emit(n_frames)
