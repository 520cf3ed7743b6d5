"""Segments of the current frame drawn as contours on the sonar view, coloured by class, with an
optional text label (the live classifier's class and confidence).

Curves and labels are pooled and only their data change from frame to frame, so redrawing at 20 Hz
creates no Qt items."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg

from sonardesk.core.segments.outline import outline_pieces
from sonardesk.core.segments.pipeline import StoredSegment
from sonardesk.core.session.palette import UNLABELLED
from sonardesk.core.sonar import PolarFrame

from .sonar_view import OverlayLayer


class SegmentOverlay(OverlayLayer):
    name = "segments"

    def __init__(self):
        super().__init__()
        self.segments: list[StoredSegment] = []
        self.colors: dict[int, str] = {}          # segment id -> colour
        self.suggested: dict[int, str] = {}       # segment id -> colour (dashed: not confirmed)
        self.texts: dict[int, str] = {}           # segment id -> label drawn beside it
        self.selected: int | None = None
        self.any_frame = False                    # live results: drawn over whichever frame is shown
        self._curves: list[pg.PlotCurveItem] = []
        self._labels: list[pg.TextItem] = []
        self._outlines: dict[int, tuple[int, list[np.ndarray]]] = {}   # id(mask) -> (segment id, its pieces' outlines)
        self.n_drawn = self.n_texts = 0

    def set_segments(self, segments, colors, suggested, selected, texts=None, any_frame: bool = False) -> None:
        self.segments, self.colors, self.suggested, self.selected = segments, colors, suggested, selected
        self.texts, self.any_frame = texts or {}, any_frame
        if self.view is not None:
            self.update(self.view.frame)

    def detach(self) -> None:
        if self.view is not None:
            for it in self._curves + self._labels:
                self.view.plot.removeItem(it)
        self._curves, self._labels = [], []
        super().detach()

    def _outline(self, s: StoredSegment) -> list[np.ndarray]:
        """The outlines of the segment's pieces (outline_pieces: a grown segment's scraps, a join's pieces)."""
        if s.outline is not None:
            return [s.outline]
        key = id(s.mask)
        hit = self._outlines.get(key)
        if hit is None or hit[0] != s.id:
            hit = (s.id, outline_pieces(s.mask, int(s.features.get("bridge", 0))))
            if len(self._outlines) > 512:
                self._outlines.clear()
            self._outlines[key] = hit
        return hit[1]

    def _curve(self, k: int) -> pg.PlotCurveItem:
        while len(self._curves) <= k:
            item = pg.PlotCurveItem()
            item.setZValue(15)
            self.view.plot.addItem(item)
            self._curves.append(item)
        return self._curves[k]

    def _label(self, k: int) -> pg.TextItem:
        while len(self._labels) <= k:
            item = pg.TextItem(anchor=(0, 1))
            item.setZValue(16)
            self.view.plot.addItem(item)
            self._labels.append(item)
        return self._labels[k]

    def _ring_label_boxes(self) -> list:
        """Where the view's range-ring and bearing labels sit (anchored at their bottom centre)."""
        px, py = self.view.plot.vb.viewPixelSize()
        out = []
        for it in getattr(self.view, "_grid_items", []):
            if isinstance(it, pg.TextItem):
                p = it.pos()
                w = (7 * len(it.toPlainText()) + 4) * px
                out.append((p.x() - w / 2, p.y(), p.x() + w / 2, p.y() + 15 * py))
        return out

    def _free_spot(self, placed: list, x: float, y: float, n_chars: int) -> tuple[float, float]:
        """Where a label of n_chars can go near (x, y) without covering one already placed (or a ring
        label at the fan's edge): moved down a line at a time, at most 8 lines."""
        px, py = self.view.plot.vb.viewPixelSize()
        w, h = (7 * n_chars + 4) * px, 15 * py
        for k in range(9):
            yy = y - k * h
            box = (x, yy - h, x + w, yy)
            if not any(box[0] < b[2] and b[0] < box[2] and box[1] < b[3] and b[1] < box[3] for b in placed):
                placed.append(box)
                return x, yy
        placed.append((x, y - h, x + w, y))
        return x, y

    def update(self, frame: PolarFrame | None) -> None:
        if self.view is None:
            return
        n_curves = n_labels = 0
        placed = self._ring_label_boxes()
        if frame is not None and self.visible:
            for s in self.segments:
                if s.frame_idx != frame.index and not self.any_frame:
                    continue
                pieces = [c for c in self._outline(s) if len(c)]
                if not pieces:
                    continue
                rs, ths = [], []
                for c in pieces:                 # each piece closed, NaN between them (connect="finite")
                    r = np.interp(c[:, 0] + s.bbox[0], np.arange(frame.n_bins), frame.ranges)
                    th = np.interp(c[:, 1] + s.bbox[2], np.arange(frame.n_beams), frame.bearings)
                    rs += [r, r[:1], [np.nan]]
                    ths += [th, th[:1], [np.nan]]
                x, y = self.view.to_view(np.concatenate(rs)[:-1], np.concatenate(ths)[:-1])
                col = self.colors.get(s.id) or self.suggested.get(s.id) or UNLABELLED
                dashed = s.id in self.suggested and s.id not in self.colors
                style = pg.QtCore.Qt.DashLine if dashed else pg.QtCore.Qt.SolidLine
                sel = s.id == self.selected
                item = self._curve(n_curves)
                item.setData(x, y, pen=pg.mkPen("w" if sel else col, width=3 if sel else 1.5, style=style),
                             connect="finite")
                item.setVisible(True)
                n_curves += 1
                text = self.texts.get(s.id)
                if text:
                    lab = self._label(n_labels)
                    lab.setText(text, color=col)
                    k = int(np.nanargmax(x))
                    lab.setPos(*self._free_spot(placed, float(x[k]), float(y[k]), len(text)))
                    lab.setVisible(True)
                    n_labels += 1
        self.n_drawn, self.n_texts = n_curves, n_labels
        for item in self._curves[n_curves:]:
            item.setVisible(False)
        for item in self._labels[n_labels:]:
            item.setVisible(False)
