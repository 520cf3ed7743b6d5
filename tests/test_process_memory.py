"""Resident memory over a long dive: freed pings go back to the system (core/process_memory.py)."""

from __future__ import annotations

import os
import platform
import subprocess
import sys

import pytest

_FRAGMENT = r"""
import time
import numpy as np
import sonardesk.app                                   # what the window and every command import first
def rss():
    with open("/proc/self/status") as f:
        return next(int(l.split()[1]) for l in f if l.startswith("VmRSS")) / 1024
a = np.ones(1_500_000 // 8); del a                     # glibc raises its mmap threshold on this free
keep, pings = [], []
for k in range(200):                                   # 300 MB of pings, small objects kept between them
    pings.append(np.ones(1_500_000 // 8))
    keep.append(bytearray(2000))
peak = rss()
pings.clear()
t0 = time.monotonic()
while rss() > 100 and time.monotonic() - t0 < WAIT_S:  # the trimmer's round comes within TRIM_EVERY_S
    time.sleep(0.2)
print(peak, rss())
"""

GLIBC = platform.system() == "Linux" and platform.libc_ver()[0] == "glibc"


def _after_freeing(mode: str, wait_s: float) -> tuple[float, float]:
    env = dict(os.environ, SONARDESK_MALLOC=mode)
    out = subprocess.run([sys.executable, "-c", _FRAGMENT.replace("WAIT_S", str(wait_s))], env=env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    peak, end = (float(v) for v in out.stdout.split())
    assert peak > 250
    return peak, end


@pytest.mark.skipif(not GLIBC, reason="malloc_trim and mallopt are glibc's")
def test_freed_pings_go_back_to_the_system_in_the_window_and_every_command():
    """300 MB of pings freed between small objects that live on: with the product's default (glibc's
    thresholds, trimmed every TRIM_EVERY_S) and with fixed thresholds resident memory falls back under
    100 MB; with glibc left alone (SONARDESK_MALLOC=system) it stays above 250 MB, so the test can tell."""
    from sonardesk.core import process_memory
    assert _after_freeing("trim", 3 * process_memory.TRIM_EVERY_S)[1] < 100
    assert _after_freeing("fixed", 0)[1] < 100
    assert _after_freeing("system", 2)[1] > 250


def test_the_cure_in_force_is_named_and_applied_once():
    from sonardesk.core import process_memory
    assert process_memory.keep_memory_returnable() == (process_memory.mode() if GLIBC else "none")
    if GLIBC and process_memory.mode() == "trim":
        assert process_memory._trimmer is not None and process_memory._trimmer.is_alive()
        first = process_memory._trimmer
        process_memory.keep_memory_returnable()
        assert process_memory._trimmer is first
