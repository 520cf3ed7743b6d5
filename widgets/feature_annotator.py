"""Feature annotator on the sonar view: click to add 3-6 features (stored as sub-pixel range and bearing),
drag to adjust, right-click to delete, Enter to accept (with the time the operator took), Esc to skip."""

from __future__ import annotations

import time

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore

from sonardesk.core.session import SetFrameFeatures
from sonardesk.core.sonar import PolarFrame

from .labels import frame_label
from .sonar_view import OverlayLayer


class FeatureAnnotator(QtCore.QObject, OverlayLayer):
    """While a frame is being annotated, clicks on it add features; clicks on any other frame are refused
    with a message (never silently). Accepted features stay drawn on their frame."""

    accepted = QtCore.Signal(int, int)     # frame, number of features
    skipped = QtCore.Signal(int)
    status = QtCore.Signal(str)            # what the operator should know now (the window shows it)
    name = "features"
    MAX_FEATURES = 6

    def __init__(self, session=None):
        QtCore.QObject.__init__(self)
        OverlayLayer.__init__(self)
        self.session = session
        self.active_frame: int | None = None
        self.points: list[list[float]] = []     # [r, theta]
        self._targets: list[pg.TargetItem] = []
        self._stored: pg.ScatterPlotItem | None = None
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

    @property
    def on_active_frame(self) -> bool:
        return self.active_frame is not None and self.view is not None and self.view.frame is not None \
            and self.view.frame.index == self.active_frame

    def back_to_frame(self) -> None:
        """Show the frame being annotated again."""
        if self.active_frame is not None and self.session is not None:
            self.session.current_index = self.active_frame

    def _clicked(self, r: float, theta: float, modifiers=None) -> None:
        if self.active_frame is None or self.view is None or self.view.frame is None:
            return
        if not self.on_active_frame:
            self.status.emit(f"annotating {frame_label(self.active_frame)}, but {frame_label(self.view.frame.index)} "
                             f"is shown: that click was not added. Press G to go back.")
            return
        if len(self.points) >= self.MAX_FEATURES:
            self.status.emit(f"at most {self.MAX_FEATURES} features a frame: drag one or right-click to delete it")
            return
        self.points.append([r, theta])
        self._say_count()
        self._redraw()

    def _say_count(self) -> None:
        self.status.emit(f"{len(self.points)} feature(s) on {frame_label(self.active_frame)}"
                         + ("; Enter accepts" if len(self.points) >= 3 else f"; {3 - len(self.points)} more needed"))

    def _right_clicked(self, r: float, theta: float) -> None:
        if self.active_frame is not None:
            self.delete_nearest(r, theta)

    def delete_nearest(self, r: float, theta: float) -> None:
        if not self.points:
            return
        x, y = self.view.to_view(r, theta)
        d = [np.hypot(*(np.subtract(self.view.to_view(*p), (x, y)))) for p in self.points]
        del self.points[int(np.argmin(d))]
        self._say_count()             # the status bar said the count before the delete
        self._redraw()

    def accept(self) -> bool:
        if self.active_frame is None or self.session is None:
            return False
        if not self.on_active_frame:
            self.status.emit(f"go back to {frame_label(self.active_frame)} (G) to accept its features")
            return False
        if len(self.points) < 3:
            self.status.emit(f"click at least 3 features before accepting ({len(self.points)} so far)")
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
        self._draw_stored()
        if not self.on_active_frame:
            return
        for k, (r, th) in enumerate(self.points):
            x, y = self.view.to_view(r, th)
            t = pg.TargetItem((float(x), float(y)), size=14, pen=pg.mkPen("#ffb000", width=2), movable=True,
                              label=str(k + 1), labelOpts={"color": "#ffb000"})
            t.setZValue(30)
            t.sigPositionChangeFinished.connect(lambda item, k=k: self._moved(k, item))
            self.view.plot.addItem(t)
            self._targets.append(t)

    def _draw_stored(self) -> None:
        """Accepted features of the shown frame (not the one being edited) stay visible, as green crosses."""
        if self._stored is None:
            self._stored = pg.ScatterPlotItem(size=11, symbol="x", pen=None, brush=pg.mkBrush("#009e73"))
            self._stored.setZValue(29)
            self.view.plot.addItem(self._stored)
        f = self.view.frame
        if f is None or f.index is None or self.session is None or self.on_active_frame:
            self._stored.setData([], [])
            return
        feats = self.session.features(f.index)
        if not feats:
            self._stored.setData([], [])
            return
        x, y = self.view.to_view([r for _, r, _ in feats], [t for _, _, t in feats])
        self._stored.setData(np.atleast_1d(x), np.atleast_1d(y))

    def update(self, frame: PolarFrame | None) -> None:
        self._redraw()
