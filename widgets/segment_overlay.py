"""Segments of the current frame drawn as contours on the sonar view, coloured by class."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6 import QtGui

from sonardesk.core.segments.outline import outline
from sonardesk.core.segments.pipeline import StoredSegment
from sonardesk.core.sonar import PolarFrame

from .sonar_view import OverlayLayer


class SegmentOverlay(OverlayLayer):
    name = "segments"

    def __init__(self):
        super().__init__()
        self.segments: list[StoredSegment] = []
        self.colors: dict[int, str] = {}          # segment id -> colour
        self.suggested: dict[int, str] = {}       # segment id -> colour (dashed: not confirmed)
        self.selected: int | None = None
        self._items: list = []

    def set_segments(self, segments, colors, suggested, selected) -> None:
        self.segments, self.colors, self.suggested, self.selected = segments, colors, suggested, selected
        if self.view is not None:
            self.update(self.view.frame)

    def detach(self) -> None:
        self._clear()
        super().detach()

    def _clear(self) -> None:
        for it in self._items:
            self.view.plot.removeItem(it)
        self._items = []

    def update(self, frame: PolarFrame | None) -> None:
        if self.view is None:
            return
        self._clear()
        if frame is None or not self.visible:
            return
        for s in self.segments:
            if s.frame_idx != frame.index:
                continue
            c = outline(s.mask, int(s.features.get("bridge", 0)))
            if len(c) == 0:
                continue
            bins = c[:, 0] + s.bbox[0]
            beams = c[:, 1] + s.bbox[2]
            r = np.interp(bins, np.arange(frame.n_bins), frame.ranges)
            th = np.interp(beams, np.arange(frame.n_beams), frame.bearings)
            x, y = self.view.to_view(np.append(r, r[0]), np.append(th, th[0]))
            col = self.colors.get(s.id) or self.suggested.get(s.id) or "#ff5050"
            style = pg.QtCore.Qt.DashLine if s.id in self.suggested and s.id not in self.colors else pg.QtCore.Qt.SolidLine
            width = 3 if s.id == self.selected else 1.5
            pen = pg.mkPen("w" if s.id == self.selected else col, width=width, style=style)
            item = pg.PlotCurveItem(x, y, pen=pen)
            item.setZValue(15)
            self.view.plot.addItem(item)
            self._items.append(item)
