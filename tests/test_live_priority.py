"""Live work priority: in the background the live children starve on a busy machine and say so; shared
with the display they keep up. Real processes, real CPU load (spinning processes on every core, bounded)."""

from __future__ import annotations

import multiprocessing as mp
import os
import time

import pytest

from sonardesk.core.live.priority import LivePriority, live_priority, set_live_priority, starved_message
from sonardesk.core.live.process import LiveProcess

ECHO = "sonardesk.core.live.process:echo_worker"


def _spin(seconds: float, spinning) -> None:
    spinning.set()
    stop_at = time.perf_counter() + seconds
    while time.perf_counter() < stop_at:
        pass


def _results_under_load(priority: LivePriority, load_s: float):
    got = []
    proc = LiveProcess(ECHO, (), lambda i, r, lat: got.append((i, r)), name="t", priority=priority)
    try:
        assert proc.ready.wait(30) and proc.failed is None
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 2
        ctx = mp.get_context("spawn")
        spinning = [ctx.Event() for _ in range(cores)]
        hogs = [ctx.Process(target=_spin, args=(load_s + 5.0, e), daemon=True) for e in spinning]
        for h in hogs:
            h.start()
        assert all(e.wait(30) for e in spinning)         # every core has its spinner
        time.sleep(0.2)
        t0 = time.perf_counter()
        proc.offer(1, {"value": 7, "cpu_s": 0.2})        # a frame's work, several times over
        starved_seen = False
        deadline = t0 + load_s
        while time.perf_counter() < deadline and not got:
            starved_seen |= proc.starved
            time.sleep(0.05)
        during = list(got)
        for h in hogs:                                   # the load ends
            h.terminate()
            h.join(timeout=10)
        end = time.perf_counter() + 30
        while not got and time.perf_counter() < end:      # the load is gone: the frame is done after all
            time.sleep(0.05)
        return during, list(got), starved_seen, proc
    finally:
        proc.stop()


@pytest.mark.skipif(not hasattr(os, "SCHED_IDLE"), reason="SCHED_IDLE is Linux's")
def test_background_children_starve_on_a_busy_machine_and_shared_ones_keep_up():
    during, after, starved, proc = _results_under_load(LivePriority.BACKGROUND, 3.5)
    assert during == [] and starved, "in the background, nothing runs while every core is busy, and it is said"
    assert after == [(1, (7, 0))] and proc.done == 1 and not proc.starved
    during, after, starved, proc = _results_under_load(LivePriority.SHARED, 3.5)
    assert during == [(1, (7, 0))] and not starved, "shared, the frame is done beside the load"
    line = starved_message("naming", 4.2, 12)
    assert "4 s" in line and "12 frames dropped" in line and "Shared" in line
    assert "Shared" not in starved_message("naming", 3.0, 0, LivePriority.SHARED)      # already chosen


def test_the_priority_is_a_preference_with_a_default_and_a_clear_error(monkeypatch):
    assert live_priority() is LivePriority.BACKGROUND
    monkeypatch.setenv("SONARDESK_LIVE_PRIORITY", "shared")
    assert live_priority() is LivePriority.SHARED
    assert set_live_priority("background") is LivePriority.BACKGROUND     # the user's choice over the environment
    assert set_live_priority(None) is LivePriority.SHARED
    with pytest.raises(ValueError, match="unknown live work priority 'fast': use one of background, shared"):
        LivePriority.parse("fast")
    monkeypatch.delenv("SONARDESK_LIVE_PRIORITY")
    proc = LiveProcess(ECHO, (), lambda *a: None, name="t")
    try:
        assert proc.ready.wait(30) and proc.stats()["priority"] == "background"
        if hasattr(os, "SCHED_IDLE"):
            assert os.sched_getscheduler(proc._p.pid) == os.SCHED_IDLE
    finally:
        proc.stop()
    proc = LiveProcess(ECHO, (), lambda *a: None, name="t", priority=LivePriority.SHARED)
    try:
        assert proc.ready.wait(30)
        if hasattr(os, "SCHED_IDLE"):
            assert os.sched_getscheduler(proc._p.pid) == os.SCHED_OTHER
            assert os.getpriority(os.PRIO_PROCESS, proc._p.pid) == os.getpriority(os.PRIO_PROCESS, 0)
    finally:
        proc.stop()
