"""The peak rule's parameters (h_peak, win_sz, D_seg, MinSegSize, MaxSegSize, grow fraction) as the
Segments panel shows them: a change asks for a preview on the current frame, the button for them to
be applied to the unlabelled frames. The panel does both; this box only holds the values."""

from __future__ import annotations

from dataclasses import replace

from PySide6 import QtCore, QtWidgets

from sonardesk.core.segments.params import SegmentationParams


class PeakParamsBox(QtWidgets.QGroupBox):
    changed = QtCore.Signal()            # a value was edited (not when the session's were shown)
    apply_requested = QtCore.Signal()

    def __init__(self, parent=None):
        super().__init__("Peak rule parameters (preview on this frame)", parent)
        pf = QtWidgets.QFormLayout(self)
        self.h_peak = QtWidgets.QDoubleSpinBox(maximum=1e6, decimals=1)
        self.win_sz = QtWidgets.QSpinBox(minimum=2, maximum=5000)
        self.d_seg = QtWidgets.QSpinBox(minimum=0, maximum=50)
        self.min_seg = QtWidgets.QSpinBox(minimum=1, maximum=10**6)
        self.max_seg = QtWidgets.QSpinBox(minimum=1, maximum=10**7)
        self.grow = QtWidgets.QDoubleSpinBox(maximum=2.0, singleStep=0.05)
        self._showing = False
        for label, w in (("H_peak", self.h_peak), ("win_sz", self.win_sz), ("D_seg", self.d_seg), ("MinSegSize", self.min_seg),
                         ("MaxSegSize", self.max_seg), ("grow fraction", self.grow)):
            pf.addRow(label, w)
            w.valueChanged.connect(lambda *_: None if self._showing else self.changed.emit())
        apply = QtWidgets.QPushButton("Apply to unlabelled frames")
        apply.clicked.connect(self.apply_requested.emit)
        pf.addRow(apply)

    def show_params(self, p: SegmentationParams) -> None:
        self._showing = True
        try:
            self.h_peak.setValue(p.h_peak)
            self.win_sz.setValue(p.win_sz)
            self.d_seg.setValue(p.d_seg)
            self.min_seg.setValue(p.min_seg)
            self.max_seg.setValue(p.max_seg)
            self.grow.setValue(p.grow_fraction)
        finally:
            self._showing = False

    def params(self, base: SegmentationParams) -> SegmentationParams:
        """base (the session's) with the values shown."""
        return replace(base, h_peak=self.h_peak.value(), win_sz=self.win_sz.value(), d_seg=self.d_seg.value(),
                       min_seg=self.min_seg.value(), max_seg=self.max_seg.value(), grow_fraction=self.grow.value())
