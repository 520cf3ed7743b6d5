"""The pilot's head-up display over the sonar view: heading, depth, altitude, ping rate, latency and
drops. Navigation comes from the session at the shown ping; the live figures from whatever live source
the window connected (`live_state`, a callable returning the dive's state, or None when not live)."""

from __future__ import annotations

import math
from typing import Callable

from PySide6 import QtCore, QtWidgets

from sonardesk.core.session import Session


class SonarHud(QtWidgets.QLabel):
    def __init__(self, parent: QtWidgets.QWidget):
        super().__init__(parent)
        self.setObjectName("sonarHud")
        self.setStyleSheet("QLabel#sonarHud { background: rgba(0,0,0,160); color: #9fffa0; font-family: monospace;"
                           " font-size: 12px; padding: 4px 8px; border-radius: 4px; }")
        self.setAttribute(QtCore.Qt.WA_TransparentForMouseEvents)
        self.session: Session | None = None
        self.live_state: Callable[[], dict | None] = lambda: None
        self.altitude: float | None = None
        self.move(70, 40)
        self._live: dict | None = None        # the live figures, gathered by the timer (not per ping)
        self.timer = QtCore.QTimer(self, interval=500, timeout=self.refresh)
        self.timer.start()
        self.hide()

    def set_session(self, session: Session | None) -> None:
        if self.session is not None:
            self.session.events.current_frame.disconnect(self._on_frame)
        self.session = session
        if session is not None:
            session.events.current_frame.connect(self._on_frame)
        self.refresh()

    def _on_frame(self, _idx: int) -> None:
        self.refresh(live=False)          # 20 times a second in a dive: the nav lines only

    def lines(self) -> list[str]:
        s = self.session
        out = []
        if s is not None and len(s):
            pose = s.pose_of_frame(s.current_index)
            if pose is not None:
                out.append(f"HDG {math.degrees(pose.rpy[2]) % 360:05.1f}°  DEPTH {pose.xyz[2]:5.1f} m")
            out.append(f"ALT {'—' if self.altitude is None else f'{self.altitude:.1f} m'}  PING {s.current_index + 1}/{len(s)}")
        st = self._live
        if st:
            sonar = next((t for t in st.get("topics", []) if t["topic"] == st.get("sonar_topic")), None)
            drops = sum(c.get("dropped", 0) for c in st.get("consumers", {}).values())
            out.append(f"{'LINK' if st.get('connected') else 'NO LINK'}  {sonar['rate_hz'] if sonar else 0:4.1f} Hz  "
                       f"LAT {st.get('latency_ms_p50', 0) or 0:4.0f} ms")
            out.append(f"GAPS {sum(t['gaps'] for t in st.get('topics', []))}  DROPS {drops}  SKIP {st.get('skipped', 0)}")
        return out

    def refresh(self, live: bool = True) -> None:
        if live:
            self._live = self.live_state()
        self.setText("\n".join(self.lines()))
        self.adjustSize()
        self.raise_()
