"""Live work in a child process, for work that is mostly Python and would otherwise share the GIL with
the display: the live segment classifier runs 15-30 ms of segmentation per frame, much of it in small
numpy calls that hold the GIL; in a thread that took the display from 9 to 17-20 ms a frame played
back to back (benchmarks/bench_playback.py). In its own process it only competes for a core.

The child is `python -m sonardesk.core.live.child MODULE:BUILDER` (a clean interpreter: nothing of the
parent's __main__ is re-run). It builds its worker once from picklable arguments, says it is ready, and
then answers ("work", idx, item) messages one at a time. This side keeps at most one frame in flight and
one waiting: a newer offer replaces the waiting one (counted as dropped), so results are never more
than one frame stale and lag never queues up. Messages are length-prefixed pickles over the child's
stdin/stdout pipes: both ends are this program, nothing is read from files.
"""

from __future__ import annotations

import os
import pickle
import struct
import subprocess
import sys
import threading
import time
from collections import deque
from typing import Any, Callable, BinaryIO

import numpy as np

from .priority import STARVED_AFTER_S, LivePriority, live_priority

_LEN = struct.Struct("<Q")


def write_message(stream: BinaryIO, msg: Any) -> None:
    data = pickle.dumps(msg, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(_LEN.pack(len(data)) + data)
    stream.flush()


def _read_exact(stream: BinaryIO, n: int) -> bytes | None:
    """n bytes, or None at end of stream (a pipe hands out what it holds: read until there are n)."""
    buf = bytearray(n)
    view, got = memoryview(buf), 0
    while got < n:
        k = stream.readinto(view[got:])
        if not k:
            return None
        got += k
    return bytes(buf)


def read_message(stream: BinaryIO) -> Any | None:
    head = _read_exact(stream, _LEN.size)
    if head is None:
        return None
    data = _read_exact(stream, _LEN.unpack(head)[0])
    return None if data is None else pickle.loads(data)


class EchoWorker:
    """A diagnostic worker (`sonardesk.core.live.process:echo_worker`): answers each frame with (the
    item's first value, how many control messages arrived whole). It checks the channel itself."""

    def __init__(self):
        self.controls = 0

    def control(self, key, value) -> None:
        if key != "payload" or not isinstance(value, str):
            raise ValueError(f"unexpected control {key!r}")
        self.controls += 1

    def __call__(self, item):
        if isinstance(item, dict):            # {"value": v, "cpu_s": s}: first spend s of CPU, as a frame's work does
            _spend_cpu(float(item.get("cpu_s", 0.0)))
            item = item["value"]
        return (int(np.asarray(item).flat[0]), self.controls)


def _spend_cpu(seconds: float) -> None:
    t = time.thread_time()
    while time.thread_time() - t < seconds:
        pass


def echo_worker(build_cpu_s: float = 0.0) -> EchoWorker:
    """build_cpu_s: first spend this much CPU time, as loading a model does (to test a slow build)."""
    _spend_cpu(build_cpu_s)
    return EchoWorker()


class LiveProcess:
    def __init__(self, builder: str, args: tuple, on_result: Callable[[int, Any, float], None], name: str = "live",
                 priority: LivePriority | None = None):
        self.name = name
        self.priority = priority or live_priority()
        self.on_result = on_result              # (frame index, result, latency s), on this side's reader thread
        self.ready = threading.Event()
        self.failed: str | None = None
        self.done = 0
        self.dropped = 0
        self.latencies: deque[float] = deque(maxlen=20_000)     # bounded: a dive runs for hours
        self.errors: list[str] = []
        self.warnings: list[str] = []           # the child runs, but something it was given is unusable
        self._lock = threading.Lock()
        self._write_lock = threading.Lock()     # GUI thread (offer, control) and reader thread (_next) both write
        self._busy = False
        self._pending: tuple[int, Any] | None = None
        self._sent_at: dict[int, float] = {}
        # one thread each: the builders set torch's and OpenCV's pools; BLAS's must be set before numpy loads
        env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
        self._p = subprocess.Popen([sys.executable, "-m", "sonardesk.core.live.child", builder, self.priority.value],
                                   stdin=subprocess.PIPE, stdout=subprocess.PIPE, bufsize=0, env=env)
        self._send(("build", args))
        self._reader = threading.Thread(target=self._read, name=f"{name}-reader", daemon=True)
        self._reader.start()

    def _send(self, msg) -> bool:
        """One whole message on the pipe: writes over 64 kB are not atomic, so two threads must not interleave."""
        try:
            with self._write_lock:
                write_message(self._p.stdin, msg)
            return True
        except (BrokenPipeError, OSError, ValueError):
            return False

    def offer(self, frame_idx: int, item: Any) -> bool:
        """Send now if the child is idle, else wait in the one slot (replacing an older waiting frame)."""
        with self._lock:
            if self._busy or not self.ready.is_set():
                if self._pending is not None:
                    self.dropped += 1
                self._pending = (frame_idx, item)
                return False
            self._busy = True
            self._sent_at[frame_idx] = time.perf_counter()
        return self._send(("work", frame_idx, item))

    def control(self, *msg) -> None:
        """A setting for the worker (for example a new model); applied before the next frame."""
        self._send(("control",) + msg)

    def _next(self) -> None:
        with self._lock:
            nxt, self._pending = self._pending, None
            self._busy = nxt is not None
            if nxt is not None:
                self._sent_at[nxt[0]] = time.perf_counter()
        if nxt is not None:
            self._send(("work",) + nxt)

    def _read(self) -> None:
        while True:
            try:
                msg = read_message(self._p.stdout)
            except (OSError, ValueError, pickle.UnpicklingError, EOFError):
                msg = None
            if msg is None:
                break
            kind = msg[0]
            if kind == "ready":
                self.warnings.extend(msg[1] if len(msg) > 1 else [])
                self.ready.set()
                self._next()
            elif kind == "warning":
                self.warnings.append(msg[1])
            elif kind == "fatal":
                self.failed = msg[1]
                self.ready.set()
                break
            elif kind in ("done", "error"):
                idx = msg[1]
                lat = time.perf_counter() - self._sent_at.pop(idx, time.perf_counter())
                if kind == "done":
                    self.done += 1
                    self.latencies.append(lat)
                    try:
                        self.on_result(idx, msg[2], lat)
                    except Exception as e:          # the receiver went away (window closing): stop quietly
                        self.errors.append(f"frame {idx}: delivering the result: {e}")
                else:
                    self.errors.append(f"frame {idx}: {msg[2]}")
                self._next()

    def stop(self, grace_s: float = 3.0, after_kill_s: float = 10.0) -> None:
        """Ask the child to stop, and kill it if it has not within grace_s. Never raises: on a loaded
        machine a killed child can take seconds to end (one starved under SCHED_IDLE beside a benchmark
        outlived a 3 s wait), and closing the window must not fail on it. A child that outlives
        after_kill_s too is noted in `errors` and reaped in the background when it ends."""
        self._send(("stop",))
        try:
            self._p.stdin.close()
        except OSError:
            pass
        try:
            self._p.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            self._p.kill()
            try:
                self._p.wait(timeout=after_kill_s)
            except subprocess.TimeoutExpired:
                self.errors.append(f"{self.name}: the child process had not ended {after_kill_s:g} s after it was killed")
                threading.Thread(target=self._p.wait, name=f"{self.name}-reaper", daemon=True).start()
        self._reader.join(timeout=2)

    @property
    def alive(self) -> bool:
        return self._p.poll() is None

    @property
    def waiting(self) -> int:
        """Frames waiting in the one slot (0 or 1): offered while the child was busy or still starting."""
        return int(self._pending is not None)

    @property
    def waited_s(self) -> float:
        """How long the frame in flight has been with the child (0 when none is)."""
        with self._lock:
            sent = list(self._sent_at.values()) if self._busy else []
        return time.perf_counter() - min(sent) if sent else 0.0

    @property
    def starved(self) -> bool:
        """Running, but one frame has waited over STARVED_AFTER_S: in the background, the machine has no
        free core for it (a frame takes 10-40 ms)."""
        return self.ready.is_set() and self.failed is None and self.waited_s > STARVED_AFTER_S

    @property
    def state(self) -> str:
        """"starting" (building its worker: loading torch and a model can take seconds, longer on a busy
        machine), "running", "failed" (self.failed says why) or "stopped"."""
        if self.failed is not None:
            return "failed"
        if not self.alive:
            return "stopped"
        return "running" if self.ready.is_set() else "starting"

    def stats(self) -> dict:
        lat = np.array(self.latencies) * 1e3
        return {"state": self.state, "priority": self.priority.value, "starved": self.starved, "done": self.done,
                "dropped": self.dropped, "errors": len(self.errors),
                "latency_ms_p50": float(np.percentile(lat, 50)) if lat.size else None,
                "latency_ms_p99": float(np.percentile(lat, 99)) if lat.size else None}
