"""Plots for results: the confusion matrix and the 2D decision regions with the training points (Fig. 10)."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6 import QtWidgets

PALETTE = ["#2ecc71", "#e74c3c", "#1abc9c", "#f1c40f", "#3498db", "#9b59b6", "#e67e22", "#95a5a6"]


class ConfusionTable(QtWidgets.QTableWidget):
    def set_matrix(self, classes: list[str], matrix) -> None:
        m = np.asarray(matrix)
        self.setRowCount(len(classes))
        self.setColumnCount(len(classes))
        self.setHorizontalHeaderLabels([f"→ {c}" for c in classes])
        self.setVerticalHeaderLabels(classes)
        for i in range(len(classes)):
            for j in range(len(classes)):
                self.setItem(i, j, QtWidgets.QTableWidgetItem(str(int(m[i, j]))))


class DecisionRegions(pg.PlotWidget):
    """Class regions of a 2-feature classifier over (log) width x height, with the segments as points."""

    def show_model(self, model, X: np.ndarray, y: np.ndarray, n: int = 160, colors: dict | None = None) -> None:
        """colors: class name -> colour (the session's, so the plot matches the rest of the window)."""
        self.clear()
        if self.plotItem.legend is None:
            self.addLegend(offset=(10, 10))
        classes = list(model.classes)
        col = [(colors or {}).get(c, PALETTE[i % len(PALETTE)]) for i, c in enumerate(classes)]
        lx = np.log10(np.maximum(X, 1e-3))
        x0, x1 = lx[:, 0].min() - 0.2, lx[:, 0].max() + 0.2
        y0, y1 = lx[:, 1].min() - 0.2, lx[:, 1].max() + 0.2
        gx, gy = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n))
        pred = model.predict(np.c_[10 ** gx.ravel(), 10 ** gy.ravel()])
        idx = np.searchsorted(classes, pred).reshape(n, n)
        lut = np.array([pg.mkColor(col[i]).getRgb() for i in range(len(classes))], np.uint8)
        lut[:, 3] = 90
        img = pg.ImageItem(lut[idx], axisOrder="row-major")
        img.setRect(x0, y0, x1 - x0, y1 - y0)
        self.addItem(img)
        for i, c in enumerate(classes):
            m = y == c
            self.plot(lx[m, 0], lx[m, 1], pen=None, symbol="o", symbolSize=6, symbolBrush=col[i],
                      symbolPen=pg.mkPen("k", width=0.5), name=f"{c} ({int(m.sum())})")
        self.setLabel("bottom", "log10 width (px²)")
        self.setLabel("left", "log10 height (px²)")
        self.setTitle("Decision regions of the 2D SVM (shaded: predicted class; dots: labelled segments)")
