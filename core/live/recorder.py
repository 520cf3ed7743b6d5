"""Every ping that arrives is appended to the session as it arrives, with the navigation received
before it, in one short transaction per ping (WAL): a killed process loses at most the ping in flight.
A full disk (or less than `min_free_bytes` left) stops the recording with a clear message; everything
written before stays. The recorder keeps every ping (its queue holds ~100 s at 20 Hz); only a disk that
stalls that long would make it drop, and those are counted."""

from __future__ import annotations

import queue
import shutil
import sqlite3
import threading
import time
from pathlib import Path
from typing import Callable

from ..session.session import Session
from ..sonar.frame import Mounting, PolarFrame, SonarSpec
from .stream_decoder import NavSample

MIN_FREE_BYTES = 200 * 1024 * 1024


class LiveRecorder:
    def __init__(self, session: Session, spec_of_stream: Callable[[], SonarSpec | None] = lambda: None,
                 mounting: Mounting | None = None,
                 on_recorded: Callable[[int, PolarFrame, int], None] | None = None,
                 min_free_bytes: int = MIN_FREE_BYTES, max_queue: int = 2000):
        self.session = session
        self.spec_of_stream = spec_of_stream
        self.mounting = mounting
        self.on_recorded = on_recorded          # (frame index, frame, arrival ns) after the ping is committed
        self.min_free = min_free_bytes
        self.q: queue.Queue = queue.Queue(maxsize=max_queue)
        self.pings = self.poses = self.dropped = 0
        self.stopped: str | None = None         # why recording stopped (disk full, an error), None while it runs
        self.disk_free = shutil.disk_usage(Path(session.path).parent).free
        self._described = len(session) > 0
        self._nav: list[tuple] = []
        self._last_disk_check = 0.0
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, name="live-recorder", daemon=True)
        self._t.start()

    # --- from the transport's thread -----------------------------------------------------------
    def ping(self, frame: PolarFrame, arrival_ns: int) -> None:
        self._put(("ping", frame, arrival_ns))

    def pose(self, p: NavSample) -> None:
        self._put(("pose", p))

    def _put(self, item) -> None:
        if self.stopped:
            return
        try:
            self.q.put_nowait(item)
        except queue.Full:
            self.dropped += 1

    # --- the recorder's thread -----------------------------------------------------------------
    def _run(self) -> None:
        self.session.store.own_writer()          # the GUI thread's reads never wait on a ping being written
        try:
            self._record()
        finally:
            self.session.store.release_writer()

    def _record(self) -> None:
        while not (self._stop.is_set() and self.q.empty()):
            try:
                item = self.q.get(timeout=0.1)
            except queue.Empty:
                continue
            if self.stopped:
                continue
            if item[0] == "pose":
                p = item[1]
                self._nav.append((p.t_ns, p.xyz, p.rpy, p.cov))
                continue
            _, frame, arrival = item
            try:
                self._check_disk()
                if not self._described:
                    spec = self.spec_of_stream() or frame.spec
                    self.session.frames.set_sonar(spec, self.mounting or self.session.mounting)
                    self._described = True
                nav, self._nav = self._nav, []
                n = self.session.record_live([frame], nav)
            except (sqlite3.OperationalError, OSError) as e:
                full = "full" in str(e).lower() or getattr(e, "errno", None) == 28
                self.stopped = (f"disk full: recording stopped at ping {self.pings}; the {self.pings} pings before "
                                f"are saved in {self.session.path}" if full else
                                f"recording stopped at ping {self.pings}: {e}")
                continue
            self.pings += 1
            self.poses += len(nav)
            if self.on_recorded is not None:
                self.on_recorded(n - 1, frame, arrival)
        if self._nav and not self.stopped:            # navigation after the last ping is kept too
            try:
                self.session.record_live([], self._nav)
                self.poses += len(self._nav)
            except sqlite3.Error:
                pass

    def _check_disk(self) -> None:
        now = time.monotonic()
        if now - self._last_disk_check < 2.0:
            return
        self._last_disk_check = now
        self.disk_free = shutil.disk_usage(Path(self.session.path).parent).free
        if self.disk_free < self.min_free:
            raise OSError(28, f"database or disk is full ({self.disk_free / 2**20:.0f} MB left)")

    @property
    def size_bytes(self) -> int:
        p = Path(self.session.path)
        return sum(q.stat().st_size for q in (p, Path(f"{p}-wal")) if q.exists())

    def stats(self) -> dict:
        return {"recorded": self.pings, "nav_samples": self.poses, "dropped": self.dropped, "queued": self.q.qsize(),
                "size_bytes": self.size_bytes, "disk_free_bytes": self.disk_free, "stopped": self.stopped}

    def close(self, timeout: float = 10.0) -> dict:
        """Write what is queued, then stop (disconnecting ends the recording cleanly)."""
        self._stop.set()
        self._t.join(timeout=timeout)
        return self.stats()
