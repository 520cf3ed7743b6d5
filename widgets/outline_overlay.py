"""The outline the operator is drawing round an object the segmenter missed: clicked points joined on
the fan, closed back to the first. The overlay only collects and draws; the app stores the segment."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg

from sonardesk.core.sonar import PolarFrame

from .overlay_layer import OverlayLayer


class OutlineOverlay(OverlayLayer):
    """Clicks while active add (r m, theta rad) points; the frame it was begun on is kept, so an outline
    never spans two pings."""

    name = "outline"

    def __init__(self):
        super().__init__()
        self.active = False
        self.points: list[tuple[float, float]] = []
        self.closed = True
        self.frame_idx: int | None = None

    def attach(self, view) -> None:
        super().attach(view)
        self.line = pg.PlotDataItem(pen=pg.mkPen((0, 230, 255), width=2, style=pg.QtCore.Qt.DashLine), symbol="o",
                                    symbolSize=7, symbolPen=pg.mkPen((0, 230, 255), width=2), symbolBrush=None)
        self.line.setZValue(45)
        view.plot.addItem(self.line)

    def detach(self) -> None:
        self.view.plot.removeItem(self.line)
        super().detach()

    def begin(self, frame_idx: int, closed: bool = True) -> None:
        """Start a line on the frame: an outline (closed, joined back to its first point) or a cut (open)."""
        self.active, self.points, self.frame_idx, self.closed = True, [], int(frame_idx), bool(closed)
        self.update(self.view.frame if self.view else None)

    def end(self) -> list[tuple[float, float]]:
        """Stop drawing; the points drawn (the caller stores them or not)."""
        pts, self.active, self.points = self.points, False, []
        self.update(self.view.frame if self.view else None)
        return pts

    def add_point(self, r: float, theta: float) -> None:
        if self.active and np.isfinite(r) and np.isfinite(theta):
            self.points.append((float(r), float(theta)))
            self.update(self.view.frame if self.view else None)

    def undo_point(self) -> None:
        if self.points:
            self.points.pop()
            self.update(self.view.frame if self.view else None)

    def update(self, frame: PolarFrame | None) -> None:
        if self.view is None:
            return
        show = self.visible and self.active and bool(self.points) and frame is not None and frame.index == self.frame_idx
        self.line.setVisible(show)
        if not show:
            return
        pts = self.points + ([self.points[0]] if len(self.points) >= 3 and self.closed else [])
        x, y = self.view.to_view([q[0] for q in pts], [q[1] for q in pts])
        self.line.setData(np.atleast_1d(x), np.atleast_1d(y))
