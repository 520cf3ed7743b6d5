"""One live pipeline for every consumer of arriving pings: the recorder first (it keeps every ping), then
the display, the informative scorer, live segment naming and the reconstruction's updates, each behind
its own bounded queue that keeps the newest ping and counts what it drops, so none can slow another or
the display.

Where each consumer runs (and why): the recorder on its own thread (SQLite releases the GIL while it
writes); the display on the GUI thread, fed by a queued signal that coalesces to the newest ping (the
ping is mapped for the view on the view's pool as it is recorded); the informative scorer and the segment
classifier each in a child process under SCHED_IDLE that reads the ping from the session file (their
Python would otherwise share the GIL, and their cores, with the display); reconstruction updates on a worker thread
after each accepted frame (operator paced, not ping paced)."""

from __future__ import annotations

from typing import Any, Callable, Protocol

from .worker import LiveWorker


class Consumer(Protocol):
    def offer(self, frame_idx: int, item: Any) -> bool: ...

    def stats(self) -> dict: ...


class LatestOnly:
    """A consumer that only ever holds the newest ping for a reader that pulls (the GUI thread): offering
    replaces what has not been taken yet (counted as dropped) and pokes `notify` once per batch."""

    def __init__(self, notify: Callable[[], None]):
        import threading
        self._lock = threading.Lock()
        self._item: tuple[int, Any] | None = None
        self.notify = notify
        self.offered = self.taken = self.dropped = 0

    def offer(self, frame_idx: int, item: Any) -> bool:
        with self._lock:
            self.offered += 1
            waiting = self._item is not None
            if waiting:
                self.dropped += 1
            self._item = (frame_idx, item)
        if not waiting:
            self.notify()
        return not waiting

    def take(self) -> tuple[int, Any] | None:
        with self._lock:
            it, self._item = self._item, None
            if it is not None:
                self.taken += 1
            return it

    def stats(self) -> dict:
        return {"offered": self.offered, "done": self.taken, "dropped": self.dropped}


class IndexFeed:
    """For a consumer that reads the ping from the session file itself (the segment child): offered the index."""

    def __init__(self, consumer):
        self.consumer = consumer

    def offer(self, frame_idx: int, _frame) -> bool:
        return self.consumer.offer(frame_idx, frame_idx)

    def stats(self) -> dict:
        return self.consumer.stats()


class IntensityFeed(IndexFeed):
    """For a consumer of the ping's intensities (the informative scorer)."""

    def offer(self, frame_idx: int, frame) -> bool:
        return self.consumer.offer(frame_idx, frame.intensity)


class LivePipeline:
    """Consumers made here (`add`) are stopped with the pipeline; consumers attached by their owner (a
    panel's scorer or classifier) are only let go: their owner stops them."""

    def __init__(self):
        self.consumers: dict[str, Consumer] = {}
        self._owned: set[str] = set()

    def attach(self, name: str, consumer: Consumer) -> Consumer:
        """An existing bounded consumer (LiveWorker, LiveScorer, LiveProcess, LatestOnly, a feed of one)."""
        self.consumers[name] = consumer
        return consumer

    def add(self, name: str, work: Callable[[Any], Any], on_result: Callable[[int, Any, float], None] | None = None,
            maxsize: int = 1, keep: str = "newest") -> LiveWorker:
        self._owned.add(name)
        return self.attach(name, LiveWorker(work, on_result or (lambda *a: None), maxsize=maxsize, keep=keep,
                                            name=f"live-{name}"))

    def release(self, name: str) -> None:
        """Stop offering to `name` (its owner keeps it)."""
        self.consumers.pop(name, None)
        self._owned.discard(name)

    def detach(self, name: str) -> None:
        c = self.consumers.pop(name, None)
        owned = name in self._owned
        self._owned.discard(name)
        if c is not None and owned and hasattr(c, "stop"):
            c.stop()

    def publish(self, frame_idx: int, item: Any) -> None:
        for c in list(self.consumers.values()):
            c.offer(frame_idx, item)

    def stats(self) -> dict:
        return {name: c.stats() for name, c in self.consumers.items()}

    def close(self) -> None:
        for name in list(self.consumers):
            self.detach(name)
