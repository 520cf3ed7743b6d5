"""How much of the machine the live children (the informative scorer, the segment namer) may take.

BACKGROUND, the default, gives the display every core it wants: the children run under SCHED_IDLE and
work only on what the window leaves (stop 40: the display's tail latency held so). On a machine that
something else keeps busy (a second program on a 2-core laptop, or the display itself under software
rendering) that is nothing at all: no frame is named or scored, and the panels say the live work is
waiting for a free core. SHARED lets the children compete like any program (niceness 0): live work keeps
up on a busy machine, and the display may stutter. The choice is the user's: File > Live work priority
in the window, --priority on the command line; it is a preference of this program, not of one session.
"""

from __future__ import annotations

import os
from enum import Enum


class LivePriority(str, Enum):
    BACKGROUND = "background"
    SHARED = "shared"

    @property
    def title(self) -> str:
        return {LivePriority.BACKGROUND: "In the background (the display first)",
                LivePriority.SHARED: "Shared with the display (keeps up on a busy machine)"}[self]

    @classmethod
    def parse(cls, text: str) -> "LivePriority":
        try:
            return cls(str(text).strip().lower())
        except ValueError:
            raise ValueError(f"unknown live work priority {text!r}: use one of "
                             f"{', '.join(p.value for p in cls)}") from None


# a live child waits this long on one frame before the panels call it starved: a frame takes 10-40 ms
STARVED_AFTER_S = 2.0

_current: LivePriority | None = None


def live_priority() -> LivePriority:
    """The priority new live children start with: the one set here, else SONARDESK_LIVE_PRIORITY, else
    BACKGROUND."""
    if _current is not None:
        return _current
    env = os.environ.get("SONARDESK_LIVE_PRIORITY")
    return LivePriority.parse(env) if env else LivePriority.BACKGROUND


def set_live_priority(p: LivePriority | str | None) -> LivePriority:
    """None: back to the default."""
    global _current
    _current = p if isinstance(p, LivePriority) or p is None else LivePriority.parse(p)
    return live_priority()


def starved_message(what: str, waited_s: float, dropped: int,
                    priority: LivePriority = LivePriority.BACKGROUND) -> str:
    """The one line a panel shows while its live child is starved."""
    why = ("the machine is busy and live work runs in the background; File > Live work priority > Shared "
           "keeps it up" if priority is LivePriority.BACKGROUND else "the machine is busy")
    return f"live {what}: waiting {waited_s:.0f} s for a free core ({why}); {dropped} frames dropped"
