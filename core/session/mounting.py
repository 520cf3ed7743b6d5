"""Where the sonar sits on the vehicle (offset and tilt), set by the operator for a live source or an
imported log. Importers assume a level sonar at the vehicle origin when the log does not say; with the
real mounting every world position (track, marks, maps, the reconstruction) is right. Undoable."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..sonar.frame import Mounting
from .commands import Command

if TYPE_CHECKING:
    from .session import Session


def mounting_from_user(xyz=(0.0, 0.0, 0.0), tilt_deg: float = 0.0, roll_deg: float = 0.0, yaw_deg: float = 0.0) -> Mounting:
    """Offset (m, vehicle frame: forward, starboard, down) and tilt in degrees, positive DOWN (how
    vendors and pilots say it); stored as pitch = -tilt (x-forward, z-down: nose down is negative)."""
    return Mounting(tuple(map(float, xyz)), (math.radians(roll_deg), -math.radians(tilt_deg), math.radians(yaw_deg)))


@dataclass
class SetMounting(Command):
    mounting: Mounting
    _old: Mounting | None = None

    @property
    def text(self) -> str:
        return f"set sonar mounting (tilt {-math.degrees(self.mounting.rpy[1]):.1f} deg)"

    def _apply(self, s: "Session", m: Mounting) -> None:
        with s.store.transaction():
            s.frames.set_sonar(s.spec, m)
            s.store.log_event("mounting", m.to_dict())
        s.events.nav_changed.emit()          # world positions derived from the track move with it

    def do(self, s: "Session") -> None:
        self._old = s.mounting
        self._apply(s, self.mounting)

    def undo(self, s: "Session") -> None:
        self._apply(s, self._old)
