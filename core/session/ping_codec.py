"""How a ping's intensities are stored: lz4 where it pays, raw where lz4 cannot shrink them.

Real pings with a dark water column shrink several fold under lz4, but a ping that is speckle all the
way out barely does: simulated Gemini pings (512 x 1500 uint16) went from 1.56 to 1.47 MB, for 2.3 ms
of the live recorder's time each, 20 times a second. So the codec watches what lz4 saves: where it
saves less than `min_saving`, the next `probe_every` pings are stored raw without trying, then lz4 is
tried again (the scene, the gain or the range may have changed). Reading needs no state: each row
names its codec, and "raw" has been a codec the reader knows from the first schema."""

from __future__ import annotations

import threading

import lz4.frame
import numpy as np


class PingCodec:
    def __init__(self, min_saving: float = 0.10, probe_every: int = 64):
        self.min_saving = min_saving
        self.probe_every = probe_every
        self._skip = 0
        self._lock = threading.Lock()

    def encode(self, intensity: np.ndarray) -> tuple[str, bytes | memoryview]:
        """(codec, blob) for one ping; the raw blob is a view of the array, copied by SQLite when bound."""
        a = np.ascontiguousarray(intensity)
        with self._lock:
            skip = self._skip > 0
            if skip:
                self._skip -= 1
        if not skip:
            blob = lz4.frame.compress(a, compression_level=0)
            if len(blob) <= (1.0 - self.min_saving) * a.nbytes:
                return "lz4", blob
            with self._lock:
                self._skip = self.probe_every
        return "raw", memoryview(a).cast("B")


def decode(codec: str, blob: bytes) -> bytes:
    """The intensity bytes of a stored ping (`zlib` is read, never written)."""
    if codec == "lz4":
        return lz4.frame.decompress(blob)
    if codec == "raw":
        return blob
    if codec == "zlib":
        import zlib
        return zlib.decompress(blob)
    raise ValueError(f"unknown frame codec {codec!r}")
