"""Resident memory over a long dive: freed pings go back to the system (core/process_memory.py)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

_FRAGMENT = r"""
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
print(peak, rss())
"""


def test_the_window_and_its_children_fix_mallocs_thresholds_where_the_c_library_is_glibc():
    """Freed pings must go back to the system, not stay in a fragmented heap (core/process_memory.py):
    300 MB of pings freed between small objects that live on return to the system with the product's
    thresholds, and stay resident with glibc's dynamic ones (SONARDESK_MALLOC=system)."""
    import platform

    from sonardesk.core.process_memory import fix_malloc_thresholds
    glibc = platform.system() == "Linux" and platform.libc_ver()[0] == "glibc"
    assert fix_malloc_thresholds() == glibc
    if not glibc:
        pytest.skip("mallopt thresholds are glibc's")
    after = {}
    for mode in ("product", "system"):
        env = dict(os.environ, SONARDESK_MALLOC=mode)
        out = subprocess.run([sys.executable, "-c", _FRAGMENT], env=env, capture_output=True, text=True, timeout=60)
        assert out.returncode == 0, out.stderr
        peak, end = (float(v) for v in out.stdout.split())
        assert peak > 250
        after[mode] = end
    assert after["product"] < 100, after          # returned
    assert after["system"] > 250, after           # glibc's own thresholds keep them: the test can tell
