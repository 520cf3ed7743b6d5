"""Following a ROS 2 bag while the vehicle records it: sqlite3 storage (each committed message, read
within a poll period of 20 ms, under one 20 Hz ping) or MCAP (each chunk as its writer closes it, see
core/io/mcap_stream.py). Messages go through the same router as the Zenoh link (core/live/routing.py),
so the recorder and the window cannot tell the sources apart."""

from __future__ import annotations

import struct
import threading
import time
from pathlib import Path
from typing import Callable

from ..sonar.frame import PolarFrame, SonarSpec
from ..io.mcap_stream import GrowingMcap
from ..sources.ros2_sqlite import GrowingBag
from .routing import TopicRouter
from .stream_decoder import NavSample
from .topic_stats import TopicStats


def find_storage(path: Path) -> Path | None:
    """The bag's storage file (.db3 or .mcap), given it or its folder."""
    if path.suffix in (".db3", ".mcap"):
        return path if path.exists() else None
    if not path.is_dir():
        return None
    return next(iter(sorted(path.glob("*.db3")) + sorted(path.glob("*.mcap"))), None)


class BagFollower(TopicRouter):
    kind = "bag"

    def __init__(self, path: str, sonar_topic: str | None = None, nav_topic: str | None = None,
                 on_ping: Callable[[PolarFrame, int], None] | None = None,
                 on_pose: Callable[[NavSample], None] | None = None, base_spec: SonarSpec | None = None,
                 poll_s: float = 0.02, silent_s: float = 2.0):
        self.path = Path(path)
        self.endpoint = str(self.path)
        self._init_router(self.endpoint, sonar_topic, nav_topic, on_ping, on_pose, base_spec, silent_s)
        self.poll_s = poll_s
        self.bag: GrowingBag | None = None
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, name="bag-follow", daemon=True)
        self._t.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            if self.bag is None:
                db = find_storage(self.path)
                if db is None:
                    self.problems["link"] = f"no ROS 2 bag (.db3 or .mcap) at {self.path} yet; waiting"
                    self._stop.wait(0.2)
                    continue
                self.bag = GrowingMcap(db) if db.suffix == ".mcap" else GrowingBag(db)
                self.connected = True
                self.problems.pop("link", None)
                self._log(f"following {db}")
            try:
                msgs = self.bag.new_messages()
            except (ValueError, struct.error) as e:     # not a bag, or damaged where it was written
                self.problems["link"] = f"{self.bag.path if hasattr(self.bag, 'path') else self.path}: {e}"
                self._stop.wait(0.5)
                continue
            now = time.time_ns()
            for _rid, topic, typ, _t, raw in msgs:
                self.route(topic, typ, raw, now)
            self.check_silence(now)
            if not msgs:
                self._stop.wait(self.poll_s)

    def discover(self, timeout_s: float = 1.0) -> list[dict]:
        if self.bag is None:
            return []
        return [self.topics[n].to_dict() if n in self.topics else TopicStats(n, t).to_dict()
                for n, t in sorted(self.bag.topics().values())]

    def close(self) -> None:
        self._stop.set()
        self._t.join(timeout=2)
        if self.bag is not None:
            self.bag.close()
