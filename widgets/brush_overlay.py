"""The brush's outline under the mouse: a circle of the brush's radius in the imaging plane, drawn on the
fan (and as the curve it makes in range x beam in the polar view), so the operator sees which cells a
dab takes before clicking. The overlay only draws; the app paints the segment."""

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

    def attach(self, view) -> None:
        super().attach(view)
        self.ring = pg.PlotDataItem(pen=pg.mkPen((255, 200, 0), width=2))
        self.ring.setZValue(46)
        view.plot.addItem(self.ring)
        view.hovered.connect(self.move)

    def detach(self) -> None:
        self.view.hovered.disconnect(self.move)
        self.view.plot.removeItem(self.ring)
        super().detach()

    def set_active(self, on: bool, radius_m: float | None = None, erase: bool | None = None) -> None:
        self.active = on
        self.radius_m = self.radius_m if radius_m is None else float(radius_m)
        self.erase = self.erase if erase is None else bool(erase)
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
        if not show:
            return
        r0, t0 = self.centre
        a = np.linspace(0, 2 * np.pi, 73)
        x = r0 * np.sin(t0) + self.radius_m * np.cos(a)
        y = r0 * np.cos(t0) + self.radius_m * np.sin(a)
        vx, vy = self.view.to_view(np.hypot(x, y), np.arctan2(x, y))
        self.ring.setPen(pg.mkPen((255, 90, 90) if self.erase else (255, 200, 0), width=2,
                                  style=pg.QtCore.Qt.DashLine if self.erase else pg.QtCore.Qt.SolidLine))
        self.ring.setData(np.atleast_1d(vx), np.atleast_1d(vy))
