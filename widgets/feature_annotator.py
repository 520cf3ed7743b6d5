"""Feature annotator on the sonar view: click to add 3-6 features (stored as sub-pixel range and bearing),
drag to adjust, right-click to delete, Enter to accept (with the time the operator took), Esc to skip."""

from __future__ import annotations

import time

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore

from sonardesk.core.session import SetFrameFeatures
from sonardesk.core.sonar import PolarFrame

from .sonar_view import OverlayLayer


class FeatureAnnotator(QtCore.QObject, OverlayLayer):
    accepted = QtCore.Signal(int, int)     # frame, number of features
    skipped = QtCore.Signal(int)
    name = "features"
    MAX_FEATURES = 6

    def __init__(self, session=None):
        QtCore.QObject.__init__(self)
        OverlayLayer.__init__(self)
        self.session = session
        self.active_frame: int | None = None
        self.points: list[list[float]] = []     # [r, theta]
        self._targets: list[pg.TargetItem] = []
        self._t0 = 0.0

    def attach(self, view) -> None:
        OverlayLayer.attach(self, view)
        view.clicked.connect(self._clicked)
        view.right_clicked.connect(self._right_clicked)

    def set_session(self, session) -> None:
        self.session = session
        self.stop()

    def start(self, frame: int) -> None:
        """Begin annotating this frame (the proposal queue calls this)."""
        self.active_frame = frame
        self.points = [[f[1], f[2]] for f in self.session.features(frame)] if self.session is not None else []
        self._t0 = time.monotonic()
        if self.session is not None:
            self.session.current_index = frame
        self._redraw()

    def stop(self) -> None:
        self.active_frame = None
        self.points = []
        self._redraw()

    def _clicked(self, r: float, theta: float, modifiers=None) -> None:
        if self.active_frame is None or self.view is None or self.view.frame is None:
            return
        if self.view.frame.index != self.active_frame or len(self.points) >= self.MAX_FEATURES:
            return
        self.points.append([r, theta])
        self._redraw()

    def _right_clicked(self, r: float, theta: float) -> None:
        if self.active_frame is not None:
            self.delete_nearest(r, theta)

    def delete_nearest(self, r: float, theta: float) -> None:
        if not self.points:
            return
        x, y = self.view.to_view(r, theta)
        d = [np.hypot(*(np.subtract(self.view.to_view(*p), (x, y)))) for p in self.points]
        del self.points[int(np.argmin(d))]
        self._redraw()

    def accept(self) -> bool:
        if self.active_frame is None or self.session is None or len(self.points) < 3:
            return False
        ms = (time.monotonic() - self._t0) * 1e3
        frame = self.active_frame
        self.session.commands.push(SetFrameFeatures(frame, [(i, r, th) for i, (r, th) in enumerate(self.points)],
                                                    annotate_ms=ms))
        n = len(self.points)
        self.stop()
        self.accepted.emit(frame, n)
        return True

    def skip(self) -> None:
        if self.active_frame is not None:
            f = self.active_frame
            self.stop()
            self.skipped.emit(f)

    def _moved(self, k: int, item: pg.TargetItem) -> None:
        p = item.pos()
        r, th = self.view.from_view(p.x(), p.y())
        self.points[k] = [float(r), float(th)]

    def _redraw(self) -> None:
        if self.view is None:
            return
        for t in self._targets:
            self.view.plot.removeItem(t)
        self._targets = []
        if self.active_frame is None:
            return
        for k, (r, th) in enumerate(self.points):
            x, y = self.view.to_view(r, th)
            t = pg.TargetItem((float(x), float(y)), size=14, pen=pg.mkPen("#ffb000", width=2), movable=True,
                              label=str(k + 1), labelOpts={"color": "#ffb000"})
            t.setZValue(30)
            t.sigPositionChangeFinished.connect(lambda item, k=k: self._moved(k, item))
            self.view.plot.addItem(t)
            self._targets.append(t)

    def update(self, frame: PolarFrame | None) -> None:
        self._redraw()
