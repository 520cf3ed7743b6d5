"""Resident memory that stays flat through an hour of pings.

glibc's malloc serves a large block (a ping: 200 KB to 1.5 MB) with mmap and gives it back on free,
but each such free raises its mmap threshold to the block's size ("dynamic mmap threshold", see
mallopt(3)); from then on pings are carved from the heap and its per-thread arenas, and what is freed
there fragments instead of returning. A live dive grew 1.7 MB a minute that way at 256 x 400 pings
(`benchmarks/bench_live.py --with-3d --beams 256 --bins 400`), and stayed flat with a fixed threshold.
Setting the thresholds explicitly turns the dynamic adjustment off.

The price is a page fault per 4 KB of every large array made afresh: ten 1.5 MB arrays with their
float copies took 14.7 ms instead of 3.7 (`benchmarks/bench_malloc.py`, this 2-core machine). A fixed
4 MB threshold costs nothing there, but the same dive grew 3.6 MB a minute with it. SONARDESK_MALLOC=system keeps glibc's own behaviour."""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import platform

M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD_BYTES = 128 * 1024        # glibc's own default, kept fixed
TRIM_THRESHOLD_BYTES = 1024 * 1024       # give freed heap tops back once 1 MB is free


def fix_malloc_thresholds() -> bool:
    """Fix glibc's mmap and trim thresholds for this process (threads made later included); False where
    the C library is not glibc (nothing to do) or mallopt refuses."""
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc" or os.environ.get("SONARDESK_MALLOC") == "system":
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        return bool(libc.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)) and \
            bool(libc.mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES))
    except (OSError, AttributeError):
        return False
