"""How numbers read in every panel: one convention, here.

Frames are numbered from 1 for the user ("frame 18 of 40" is index 17 inside); times are UTC clock
time (the session stores int64 ns since the epoch)."""

from __future__ import annotations

from datetime import datetime, timezone


def frame_number(idx: int) -> int:
    """The number the user reads for frame index idx."""
    return int(idx) + 1


def frame_label(idx: int, n: int | None = None) -> str:
    return f"{frame_number(idx)} of {n}" if n is not None else f"frame {frame_number(idx)}"


def utc(t_ns: int, ms: bool = True) -> str:
    d = datetime.fromtimestamp(int(t_ns) / 1e9, tz=timezone.utc)
    return d.strftime("%Y-%m-%d %H:%M:%S.%f")[: -3 if ms else -7] + " UTC"
