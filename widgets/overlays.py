"""Overlay layers on the sonar view: ground truth, the simulator's (feature points) and an imported data
set's (per-pixel masks and boxes), drawn in the session's class colours."""

from __future__ import annotations

import cv2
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

        self._shapes: list = []

    def detach(self) -> None:
        for it in (self.visible_pts, self.lost_pts, *self._shapes):
            self.view.plot.removeItem(it)
        self._shapes = []
        super().detach()

    def _clear_shapes(self) -> None:
        for it in self._shapes:
            self.view.plot.removeItem(it)
        self._shapes = []

    def _draw_imported(self, frame: PolarFrame, gt: dict) -> None:
        """Mask outlines (dotted, class colour, named) and boxes (dashed) of an imported data set."""
        v, s = self.view, self.view.session
        names = {int(k): n for k, n in (s.store.get_json("class_map") or {}).items()}
        colors = {c.name.lower(): c.color for c in s.classes()}
        m = gt.get("mask")
        if m is not None:
            for cid in np.unique(m):
                if cid <= 0:
                    continue
                name = names.get(int(cid), f"class {int(cid)}")
                col = colors.get(name.lower(), "#ffffff")
                cnts, _ = cv2.findContours((m == cid).astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
                for c in cnts:
                    c = c[:, 0, :].astype(float)                  # (beam, bin)
                    r = np.interp(c[:, 1], np.arange(frame.n_bins), frame.ranges)
                    th = np.interp(c[:, 0], np.arange(frame.n_beams), frame.bearings)
                    x, y = v.to_view(np.append(r, r[0]), np.append(th, th[0]))
                    self._add(pg.PlotCurveItem(x, y, pen=pg.mkPen(col, width=1.5, style=pg.QtCore.Qt.DotLine)))
                    if len(c) > 3:
                        t = pg.TextItem(name, color=col, anchor=(0, 1))
                        t.setPos(float(x.max()), float(y[np.argmax(x)]))
                        self._add(t)
        fan_d = s.store.get_json("fan_geometry")
        if fan_d and gt.get("objects"):
            from sonardesk.core.io.fan_images import FanSpec
            fan = FanSpec.from_dict(fan_d)
            for o in gt["objects"]:
                if not all(k in o for k in ("x", "y", "w", "h")):
                    continue
                t = np.linspace(0, 1, 12)
                u = np.concatenate([o["x"] + o["w"] * t, np.full(12, o["x"] + o["w"]), o["x"] + o["w"] * t[::-1], np.full(12, o["x"])])
                vv = np.concatenate([np.full(12, o["y"]), o["y"] + o["h"] * t, np.full(12, o["y"] + o["h"]), o["y"] + o["h"] * t[::-1]])
                r, th = fan.pixel_to_polar(u - 0.5, vv - 0.5)
                x, y = v.to_view(r, th)
                col = colors.get(str(o.get("name", "")).lower(), "#ffffff")
                self._add(pg.PlotCurveItem(x, y, pen=pg.mkPen(col, width=1, style=pg.QtCore.Qt.DashLine)))

    def _add(self, item) -> None:
        item.setZValue(19)
        self.view.plot.addItem(item)
        self._shapes.append(item)

    def update(self, frame: PolarFrame | None) -> None:
        self.visible_pts.clear()
        self.lost_pts.clear()
        v = self.view
        self._clear_shapes()
        if frame is None or not self.visible or v is None or v.session is None or frame.index is None:
            return
        imported = bool(v.session.store.get_json("class_map"))
        gt = GroundTruth(v.session).frame(frame.index, with_mask=imported)
        if not gt:
            return
        if imported:
            self._draw_imported(frame, gt)
        for pts, item in ((True, self.visible_pts), (False, self.lost_pts)):
            fs = [f for f in gt["features"] if bool(f["visible"]) == pts and v.inside(f["r"], f["theta"])]
            if fs:
                x, y = v.to_view(np.array([f["r"] for f in fs]), np.array([f["theta"] for f in fs]))
                item.setData(x, y)
