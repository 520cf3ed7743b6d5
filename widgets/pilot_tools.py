"""The pilot's tools on the sonar view: measure (distance and bearing, polygon area, height from a
shadow) and target marks drawn where they fall in the current ping. Each is an overlay layer; the marks
come from the session (marks_changed) and are added through its commands, never stored here."""

from __future__ import annotations

import math

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore

from sonardesk.core.sonar import PolarFrame
from sonardesk.core.sonar.geometry import sonar_to_polar, world_to_sonar
from sonardesk.core.sonar.measure import distance_bearing, height_from_shadow, polygon_area

from .sonar_view import OverlayLayer

MEASURE_MODES = ("distance", "area", "shadow height")


class MeasureOverlay(OverlayLayer, QtCore.QObject):
    """Clicks while active add points: two for a distance (a third starts over), any number for an area,
    two along a beam for a shadow (its near and far end) with the altitude the pilot gives."""

    name = "measure"
    measured = QtCore.Signal(str)

    def __init__(self):
        OverlayLayer.__init__(self)
        QtCore.QObject.__init__(self)
        self.active = False
        self.mode = "distance"
        self.altitude = 2.0
        self.points: list[tuple[float, float]] = []
        self.text = ""

    def attach(self, view) -> None:
        super().attach(view)
        self.line = pg.PlotDataItem(pen=pg.mkPen((255, 220, 0), width=2), symbol="+", symbolSize=12,
                                    symbolPen=pg.mkPen((255, 220, 0), width=2))
        self.label = pg.TextItem(color=(255, 230, 60), anchor=(0, 1), fill=pg.mkBrush(0, 0, 0, 170))
        for it in (self.line, self.label):
            it.setZValue(40)
            view.plot.addItem(it)

    def detach(self) -> None:
        for it in (self.line, self.label):
            self.view.plot.removeItem(it)
        super().detach()

    def set_mode(self, mode: str) -> None:
        if mode not in MEASURE_MODES:
            raise ValueError(f"measure mode {mode!r}: one of {', '.join(MEASURE_MODES)}")
        self.mode = mode
        self.clear()

    def clear(self) -> None:
        self.points = []
        self.text = ""
        self.update(self.view.frame if self.view else None)

    def add_point(self, r: float, theta: float) -> str:
        if self.mode != "area" and len(self.points) >= 2:
            self.points = []
        self.points.append((float(r), float(theta)))
        self.text = self._result()
        self.update(self.view.frame if self.view else None)
        if self.text:
            self.measured.emit(self.text)
        return self.text

    def _result(self) -> str:
        p = self.points
        if self.mode == "distance" and len(p) == 2:
            d, b = distance_bearing(p[0], p[1])
            return f"{d:.2f} m, bearing {math.degrees(b):+.1f}°"
        if self.mode == "area" and len(p) >= 3:
            return f"area {polygon_area(p):.2f} m² ({len(p)} points)"
        if self.mode == "shadow height" and len(p) == 2:
            r1, r2 = sorted(q[0] for q in p)
            try:
                return (f"height {height_from_shadow(r1, r2, self.altitude):.2f} m (shadow {r2 - r1:.2f} m, "
                        f"altitude {self.altitude:.1f} m)")
            except ValueError as e:
                return f"no height: {e}"
        return ""

    def update(self, frame: PolarFrame | None) -> None:
        if self.view is None:
            return
        show = self.visible and bool(self.points)
        self.line.setVisible(show)
        self.label.setVisible(show and bool(self.text))
        if not show:
            return
        pts = self.points + ([self.points[0]] if self.mode == "area" and len(self.points) >= 3 else [])
        x, y = self.view.to_view([q[0] for q in pts], [q[1] for q in pts])
        self.line.setData(np.atleast_1d(x), np.atleast_1d(y))
        self.label.setText(self.text)
        self.label.setPos(float(np.atleast_1d(x)[-1]), float(np.atleast_1d(y)[-1]))


class MarksOverlay(OverlayLayer):
    """Target marks that fall inside the current ping's fan (within the vertical aperture), named."""

    name = "marks"

    def attach(self, view) -> None:
        super().attach(view)
        self.pts = pg.ScatterPlotItem(symbol="t1", size=16, pen=pg.mkPen((255, 80, 200), width=2),
                                      brush=pg.mkBrush(255, 80, 200, 90))
        self.pts.setZValue(35)
        view.plot.addItem(self.pts)
        self._labels: list = []
        self.shown: list[str] = []
        self.marks: list = []                    # the session's, re-read on marks_changed (not per ping)

    def reload(self) -> None:
        s = self.view.session if self.view is not None else None
        self.marks = s.marks() if s is not None else []
        self.update(self.view.frame if self.view is not None else None)

    def detach(self) -> None:
        for it in (self.pts, *self._labels):
            self.view.plot.removeItem(it)
        self._labels = []
        super().detach()

    def update(self, frame: PolarFrame | None) -> None:
        if self.view is None:
            return
        for it in self._labels:
            self.view.plot.removeItem(it)
        self._labels, self.shown = [], []
        s = self.view.session
        if not self.visible or frame is None or s is None or frame.index is None:
            self.pts.setData([], [])
            return
        rs, ths = [], []
        pose = s.pose_of_frame(frame.index)
        for m in self.marks:
            if m.frame_idx == frame.index:
                r, th = m.r, m.theta
            elif pose is not None and m.xyz is not None:
                r, th, phi = (float(v) for v in sonar_to_polar(world_to_sonar(np.array(m.xyz), pose, frame.mounting)))
                if abs(phi) > s.spec.aperture_v / 2 + 0.05 or not self.view.inside(r, th):
                    continue
            else:
                continue
            rs.append(r)
            ths.append(th)
            self.shown.append(m.name)
        x, y = self.view.to_view(rs, ths) if rs else ([], [])
        self.pts.setData(np.atleast_1d(x), np.atleast_1d(y))
        for name, xi, yi in zip(self.shown, np.atleast_1d(x), np.atleast_1d(y)):
            t = pg.TextItem(name, color=(255, 120, 220), anchor=(0.5, 1.6))
            t.setZValue(36)
            t.setPos(float(xi), float(yi))
            self.view.plot.addItem(t)
            self._labels.append(t)
