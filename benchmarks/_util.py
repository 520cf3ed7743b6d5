"""Shared helpers for benchmarks: medians of repeated timings, JSON output."""

from __future__ import annotations

import json
import statistics
import sys
import time


def median_ms(fn, repeat: int = 50, warmup: int = 3) -> dict:
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append((time.perf_counter() - t0) * 1e3)
    ts.sort()
    return {"median_ms": round(statistics.median(ts), 3), "p90_ms": round(ts[int(0.9 * (len(ts) - 1))], 3),
            "min_ms": round(ts[0], 3), "n": len(ts)}


def emit(name: str, result: dict) -> None:
    json.dump({"benchmark": name, **result}, sys.stdout, indent=2)
    sys.stdout.write("\n")


def wait_while(playing, timeout_s: float, poll_ms: int = 50) -> None:
    """Run the Qt event loop while playing() is true (at most timeout_s). The loop sleeps between events as
    the app's does; polling processEvents instead keeps a core busy and skews every figure."""
    import time

    from PySide6 import QtCore
    t0 = time.perf_counter()
    loop = QtCore.QEventLoop()
    check = QtCore.QTimer(interval=poll_ms)
    check.timeout.connect(lambda: None if playing() and time.perf_counter() - t0 < timeout_s else loop.quit())
    check.start()
    loop.exec()
    check.stop()
