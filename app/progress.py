"""A text progress bar for long CLI runs (stderr, so stdout stays clean JSON)."""

from __future__ import annotations

import sys
import time


class TextProgress:
    def __init__(self, label: str, stream=None, enabled: bool | None = None):
        self.label = label
        self.stream = stream = sys.stderr if stream is None else stream      # the stderr of now, not of import time
        self.enabled = stream.isatty() if enabled is None else enabled
        self.t0 = time.monotonic()
        self._last = 0.0

    def __call__(self, done: int, total: int) -> bool:
        now = time.monotonic()
        if self.enabled and (now - self._last > 0.2 or done == total):
            self._last = now
            frac = done / max(total, 1)
            bar = "#" * int(30 * frac)
            rate = done / max(now - self.t0, 1e-9)
            self.stream.write(f"\r{self.label} [{bar:<30}] {done}/{total} {rate:.1f}/s")
            if done == total:
                self.stream.write("\n")
            self.stream.flush()
        return True
