"""The sonar view's range rings and bearing lines, drawn through `view.to_view` (so they follow the
fan / polar mode and a north-up rotation like every overlay)."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore

from .display import nice_step


def draw_grid(view) -> None:
    """Range rings and bearing lines (with labels) for the shown frame, through the view's to_view."""
    for it in view._grid_items:
        view.plot.removeItem(it)
    view._grid_items = []
    f = view.frame
    if f is None or not view.grid_box.isChecked():
        return
    pen = pg.mkPen((80, 200, 255, 110), width=1, style=QtCore.Qt.DashLine)
    r0, r1 = float(f.ranges[0]), float(f.ranges[-1])
    b0, b1 = float(f.bearings[0]), float(f.bearings[-1])
    step = nice_step(r1 - 0.0, 5)
    th = np.linspace(b0, b1, 90)
    for r in np.arange(step, r1 + 1e-9, step):
        if r < r0:
            continue
        x, y = view.to_view(np.full_like(th, r), th)
        _add_grid(view, pg.PlotCurveItem(x, y, pen=pen))
        tx, ty = view.to_view(r, b1)
        _add_grid(view, _label(f"{r:g} m", tx, ty))
    bstep = np.radians(15 if (b1 - b0) > np.radians(50) else 5)
    for b in np.arange(np.ceil(b0 / bstep) * bstep, b1 + 1e-9, bstep):
        rr = np.array([r0, r1])
        x, y = view.to_view(rr, np.full(2, b))
        _add_grid(view, pg.PlotCurveItem(x, y, pen=pen))
        tx, ty = view.to_view(r1 * 1.02, b)
        deg = int(round(np.degrees(b)))
        _add_grid(view, _label(f"{deg:+d}°" if deg else "0°", tx, ty))


def _label(text, x, y):
    t = pg.TextItem(text, color=(120, 210, 255), anchor=(0.5, 1.0))
    t.setPos(float(x), float(y))
    return t


def _add_grid(view, item) -> None:
    view.plot.addItem(item)
    view._grid_items.append(item)
