"""Session methods for a dive being recorded as it arrives: pings and navigation appended together in
one short transaction each (WAL: a killed process loses at most the ping in flight), written on the
recorder's thread without events; the window announces them on its own thread (`announce_live`)."""

from __future__ import annotations

import numpy as np

from ..sonar.frame import PolarFrame


class LiveRecordingMixin:
    recording: bool = False            # a live source is appending to this session now (a view state, not stored)
    live_pipeline = None               # while recording: core.live.pipeline.LivePipeline, where live workers attach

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
            self._extend_nav(nav)
        return n

    def _extend_nav(self, nav) -> None:
        """Extend the cached track in memory instead of re-reading the whole table for every ping."""
        old = self._nav
        if old is None or not len(old):
            self._nav = None                           # nothing cached to extend: read it when asked
            return
        covs = [r[3] for r in nav]
        try:
            cov = None if all(c is None for c in covs) else np.stack([np.asarray(c, float) for c in covs])
            self._nav = old.appended(np.array([r[0] for r in nav], np.int64), [r[1] for r in nav],
                                     [r[2] for r in nav], cov)                     # amortised O(k) a ping
        except (ValueError, TypeError):    # out of order, or covariance unlike the track's: read it again when asked
            self._nav = None

    def announce_live(self, n_frames: int, nav_changed: bool) -> None:
        """Tell the views what the recorder added (call on the thread that owns the views)."""
        if nav_changed:
            self.events.nav_changed.emit()
        self.events.frames_appended.emit(n_frames)
