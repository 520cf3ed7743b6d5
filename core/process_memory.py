"""Resident memory that stays flat through an hour of pings, without slowing every ping down.

glibc's malloc serves a large block (a ping: 200 KB to 1.5 MB) with mmap and gives it back on free,
but each such free raises its mmap threshold to the block's size ("dynamic mmap threshold", see
mallopt(3)); from then on pings are carved from the heap and its per-thread arenas, and what is freed
there fragments instead of returning. A live dive grew 1.7 MB a minute that way at 256 x 400 pings
(`benchmarks/bench_live.py --with-3d --beams 256 --bins 400`).

Two cures, chosen by SONARDESK_MALLOC:
- "trim" (the default): keep glibc's thresholds, which reuse heap memory for the next ping, and give
  the free pages back every TRIM_EVERY_S with malloc_trim(0), which releases the free pages inside the
  heap and every arena, not only its top. 300 MB of freed pings between live objects went back in 13 ms.
- "fixed": set the thresholds explicitly (mmap 128 KB, trim 1 MB), which turns the dynamic adjustment
  off: every large array is then mapped afresh and pays a page fault per 4 KB. Ten Gemini-size arrays
  and their float copies took 14.7 ms instead of 3.7 (`benchmarks/bench_malloc.py`), and the live
  display's p99 went from 24-43 ms to 60-64 ms (`bench_live.py --seconds 30`, three runs each).
- "system": glibc's own behaviour, nothing done.
Elsewhere than glibc nothing is done."""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import platform
import threading

M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD_BYTES = 128 * 1024        # glibc's own default, kept fixed
TRIM_THRESHOLD_BYTES = 1024 * 1024       # give freed heap tops back once 1 MB is free
TRIM_EVERY_S = 10.0

_trimmer: threading.Thread | None = None
_lock = threading.Lock()


def _libc():
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return None
    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
    except OSError:
        return None


def mode() -> str:
    """The cure in force for this process: trim, fixed or system (SONARDESK_MALLOC, default trim)."""
    m = os.environ.get("SONARDESK_MALLOC", "trim")
    return m if m in ("trim", "fixed", "system") else "trim"


def fix_malloc_thresholds() -> bool:
    """Fix glibc's mmap and trim thresholds for this process (threads made later included); False where
    the C library is not glibc or mallopt refuses."""
    libc = _libc()
    if libc is None:
        return False
    try:
        return bool(libc.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)) and \
            bool(libc.mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES))
    except AttributeError:
        return False


def trim_now() -> bool:
    """Give every free page of the heap and the arenas back to the system (ctypes releases the GIL)."""
    libc = _libc()
    if libc is None:
        return False
    try:
        libc.malloc_trim(0)
        return True
    except AttributeError:
        return False


def _trim_forever(every_s: float) -> None:
    stop = threading.Event()
    while not stop.wait(every_s):
        trim_now()


def keep_memory_returnable() -> str:
    """Apply this process's cure (see the module docstring) once; returns the mode applied, or "none"
    where the C library is not glibc."""
    global _trimmer
    if _libc() is None:
        return "none"
    m = mode()
    if m == "fixed":
        fix_malloc_thresholds()
    elif m == "trim":
        with _lock:
            if _trimmer is None:
                _trimmer = threading.Thread(target=_trim_forever, args=(TRIM_EVERY_S,), name="malloc-trim", daemon=True)
                _trimmer.start()
    return m
