"""The brush's outline under the mouse: a circle of the brush's radius in the imaging plane, drawn on the
fan (and as the curve it makes in range x beam in the polar view), so the operator sees which cells a
dab takes before clicking; while a stroke is dragged, the rings of its dabs a radius apart show the path
it will paint. The overlay only draws; the app paints the segment."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg

from sonardesk.core.sonar import PolarFrame

from .overlay_layer import OverlayLayer


class BrushOverlay(OverlayLayer):
    name = "brush"

    def __init__(self):
        super().__init__()
        self.active = False
        self.erase = False
        self.radius_m = 0.1
        self.centre: tuple[float, float] | None = None
        self.stroke: list[tuple[float, float]] | None = None
        self.stroke_erase = False

    def attach(self, view) -> None:
        super().attach(view)
        self.ring = pg.PlotDataItem(pen=pg.mkPen((255, 200, 0), width=2), connect="finite")
        self.ring.setZValue(46)
        view.plot.addItem(self.ring)
        self.path = pg.PlotDataItem(connect="finite")
        self.path.setZValue(45)
        view.plot.addItem(self.path)
        view.hovered.connect(self.move)

    def detach(self) -> None:
        self.view.hovered.disconnect(self.move)
        self.view.plot.removeItem(self.ring)
        self.view.plot.removeItem(self.path)
        super().detach()

    def set_active(self, on: bool, radius_m: float | None = None, erase: bool | None = None) -> None:
        self.active = on
        self.radius_m = self.radius_m if radius_m is None else float(radius_m)
        self.erase = self.erase if erase is None else bool(erase)
        self.update(self.view.frame if self.view else None)

    def set_stroke(self, path: list[tuple[float, float]] | None, erase: bool = False) -> None:
        """The stroke being dragged (None: none)."""
        self.stroke = None if not path else list(path)
        self.stroke_erase = bool(erase)
        if path:
            self.centre = path[-1]
        self.update(self.view.frame if self.view else None)

    def move(self, r: float, theta: float) -> None:
        self.centre = (float(r), float(theta)) if np.isfinite(r) and np.isfinite(theta) else None
        if self.active:
            self.update(self.view.frame if self.view else None)

    def update(self, frame: PolarFrame | None) -> None:
        if self.view is None:
            return
        show = self.visible and self.active and self.centre is not None and frame is not None
        self.ring.setVisible(show)
        self.path.setVisible(show and self.stroke is not None)
        if not show:
            return
        self.ring.setPen(self._pen(self.erase))
        self.ring.setData(*self._rings([self.centre]))
        if self.stroke is not None:
            pen = self._pen(self.stroke_erase)
            c = pen.color()
            c.setAlpha(150)
            pen.setColor(c)
            pen.setWidthF(1.0)
            self.path.setPen(pen)
            self.path.setData(*self._rings(self._spaced(self.stroke)))

    def _pen(self, erase: bool):
        return pg.mkPen((255, 90, 90) if erase else (255, 200, 0), width=2,
                        style=pg.QtCore.Qt.DashLine if erase else pg.QtCore.Qt.SolidLine)

    def _spaced(self, path: list[tuple[float, float]]) -> list[tuple[float, float]]:
        """Points of the path about a radius apart in the imaging plane (the stroke paints every quarter)."""
        xy = np.array([(r * np.sin(t), r * np.cos(t)) for r, t in path])
        d = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
        at = np.linspace(0.0, d[-1], max(2, int(d[-1] / self.radius_m) + 2))
        x, y = np.interp(at, d, xy[:, 0]), np.interp(at, d, xy[:, 1])
        return list(zip(np.hypot(x, y), np.arctan2(x, y)))

    def _rings(self, centres) -> tuple[np.ndarray, np.ndarray]:
        """Circles of the brush's radius round each centre, in view coordinates, NaN between them."""
        a = np.append(np.linspace(0, 2 * np.pi, 73), np.nan)
        xs, ys = [], []
        for r0, t0 in centres:
            x = r0 * np.sin(t0) + self.radius_m * np.cos(a)
            y = r0 * np.cos(t0) + self.radius_m * np.sin(a)
            vx, vy = self.view.to_view(np.hypot(x, y), np.arctan2(x, y))
            xs.append(np.atleast_1d(vx))
            ys.append(np.atleast_1d(vy))
        return np.concatenate(xs), np.concatenate(ys)
