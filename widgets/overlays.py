"""Overlay layers on the sonar view: the simulator's ground truth and the operator's clicked features."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg

from sonardesk.core.session.ground_truth import GroundTruth
from sonardesk.core.sonar import PolarFrame

from .sonar_view import OverlayLayer


class GroundTruthOverlay(OverlayLayer):
    """True feature points: visible ones as green rings, lost ones (shadowed, outside the aperture) as grey crosses."""

    name = "ground truth"

    def attach(self, view) -> None:
        super().attach(view)
        self.visible_pts = pg.ScatterPlotItem(symbol="o", size=14, pen=pg.mkPen((60, 255, 90), width=2), brush=None)
        self.lost_pts = pg.ScatterPlotItem(symbol="x", size=10, pen=pg.mkPen((160, 160, 160), width=1),
                                           brush=pg.mkBrush(160, 160, 160))
        for it in (self.visible_pts, self.lost_pts):
            it.setZValue(20)
            view.plot.addItem(it)

    def detach(self) -> None:
        for it in (self.visible_pts, self.lost_pts):
            self.view.plot.removeItem(it)
        super().detach()

    def update(self, frame: PolarFrame | None) -> None:
        self.visible_pts.clear()
        self.lost_pts.clear()
        v = self.view
        if frame is None or not self.visible or v is None or v.session is None or frame.index is None:
            return
        gt = GroundTruth(v.session).frame(frame.index, with_mask=False)
        if not gt:
            return
        for pts, item in ((True, self.visible_pts), (False, self.lost_pts)):
            fs = [f for f in gt["features"] if bool(f["visible"]) == pts and v.inside(f["r"], f["theta"])]
            if fs:
                x, y = v.to_view(np.array([f["r"] for f in fs]), np.array([f["theta"] for f in fs]))
                item.setData(x, y)
