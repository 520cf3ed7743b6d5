"""Per-topic figures of a live link: messages, bytes, rate over the last 40, and gaps (messages missed,
from each publisher's sequence numbers)."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

from .stream_decoder import NAV_TYPES, SONAR_TYPES


@dataclass
class TopicStats:
    topic: str
    msgtype: str
    count: int = 0
    bytes: int = 0
    gaps: int = 0                      # messages missed (sequence numbers skipped)
    last_ns: int = 0
    _arrivals: deque = field(default_factory=lambda: deque(maxlen=40))
    _seq: dict = field(default_factory=dict)

    def seen(self, now_ns: int, att) -> None:
        self.count += 1
        self.last_ns = now_ns
        self._arrivals.append(now_ns)
        if att is not None:
            seq, _, gid = att
            last = self._seq.get(gid)
            if last is not None and seq > last + 1:
                self.gaps += seq - last - 1
            self._seq[gid] = seq

    @property
    def rate_hz(self) -> float:
        a = self._arrivals
        return (len(a) - 1) / ((a[-1] - a[0]) / 1e9) if len(a) > 2 and a[-1] > a[0] else 0.0

    def to_dict(self) -> dict:
        return {"topic": self.topic, "type": self.msgtype, "count": self.count, "bytes": self.bytes,
                "gaps": self.gaps, "rate_hz": round(self.rate_hz, 2),
                "role": "sonar" if self.msgtype in SONAR_TYPES else "navigation" if self.msgtype in NAV_TYPES else ""}
