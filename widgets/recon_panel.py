"""The Reconstruction panel: the stored runs of this session (when, which frames, landmarks, sigma, error
against the truth when known), to compare; the selected run is the one the 3D pane draws."""

from __future__ import annotations

import numpy as np
from PySide6 import QtCore, QtWidgets

from sonardesk.core.session import Session

from .labels import utc


class ReconstructionPanel(QtWidgets.QWidget):
    selected = QtCore.Signal(int)          # reconstruction id to draw
    run_requested = QtCore.Signal(object)  # "annotated" | "proposed" | [frame indices]

    COLUMNS = ["#", "made", "frames", "landmarks", "median σ (cm)", "SSE (cm²)", "shape SSE (cm²)", "solve (ms)"]

    def __init__(self, session: Session | None = None, parent=None):
        super().__init__(parent)
        self.session: Session | None = None
        self.table = QtWidgets.QTableWidget(0, len(self.COLUMNS))
        self.table.setHorizontalHeaderLabels(self.COLUMNS)
        self.table.setSelectionBehavior(QtWidgets.QAbstractItemView.SelectRows)
        self.table.setEditTriggers(QtWidgets.QAbstractItemView.NoEditTriggers)
        self.table.itemSelectionChanged.connect(self._picked)
        run = QtWidgets.QPushButton("Reconstruct annotated frames")
        run.clicked.connect(lambda: self.run_requested.emit("annotated"))
        runp = QtWidgets.QPushButton("… accepted proposals only")
        runp.clicked.connect(lambda: self.run_requested.emit("proposed"))
        pick = QtWidgets.QPushButton("… hand-picked frames…")
        pick.setToolTip("Choose which annotated frames the reconstruction uses")
        pick.clicked.connect(self.pick_frames)
        self.follow = QtWidgets.QCheckBox("Follow edits (re-run when clicks change; Ctrl+Z undoes them)")
        self.follow.setChecked(True)
        self.info = QtWidgets.QLabel("no reconstruction yet")
        self.info.setWordWrap(True)
        lay = QtWidgets.QVBoxLayout(self)
        row = QtWidgets.QHBoxLayout()
        row.addWidget(run)
        row.addWidget(runp)
        row.addWidget(pick)
        lay.addLayout(row)
        lay.addWidget(self.follow)
        lay.addWidget(self.table, 1)
        lay.addWidget(self.info)
        self.set_session(session)

    def set_session(self, session: Session | None) -> None:
        if self.session is not None:
            self.session.events.reconstructions_changed.disconnect(self.refresh)
        self.session = session
        if session is not None:
            session.events.reconstructions_changed.connect(self.refresh)
        self.refresh()

    def refresh(self) -> None:
        s = self.session
        runs = s.reconstructions() if s is not None else []
        self.table.blockSignals(True)
        self.table.setRowCount(len(runs))
        for r, (rid, made, inputs, result) in enumerate(runs):
            rep = result.get("report", {})
            sig = sorted(rep.get("sigma_m", {}).values())
            truth = rep.get("truth", {}) or {}
            vals = [rid, utc(made, ms=False), len(inputs.get("frames", [])), len(result.get("landmarks", {})),
                    f"{100 * sig[len(sig) // 2]:.1f}" if sig else "—", _num(truth.get("sse_cm2")),
                    _num(truth.get("sse_shape_cm2")), _num(rep.get("solve_ms"))]
            for c, v in enumerate(vals):
                it = QtWidgets.QTableWidgetItem(str(v))
                it.setData(QtCore.Qt.UserRole, rid)
                self.table.setItem(r, c, it)
        self.table.blockSignals(False)
        if runs:
            self.table.selectRow(len(runs) - 1)
            self.info.setText(f"{len(runs)} stored run(s); the 3D pane shows the selected one")
        else:
            self.info.setText("no reconstruction yet: accept annotated frames, or press Reconstruct")

    def pick_frames(self) -> None:
        """A dialog listing the annotated frames (with their click counts), all ticked; OK reconstructs
        from the ticked ones."""
        s = self.session
        if s is None:
            return
        dlg = FramePicker(s, self)
        if dlg.exec() == QtWidgets.QDialog.Accepted:
            frames = dlg.chosen()
            if len(frames) < 2:
                self.info.setText("pick at least two annotated frames")
                return
            self.run_requested.emit(frames)

    def _picked(self) -> None:
        items = self.table.selectedItems()
        if items:
            self.selected.emit(int(items[0].data(QtCore.Qt.UserRole)))


def _num(v) -> str:
    return "—" if v is None or (isinstance(v, float) and not np.isfinite(v)) else f"{v:.1f}"


class FramePicker(QtWidgets.QDialog):
    """Tick the annotated frames a reconstruction should use (frame numbers as shown, from 1)."""

    def __init__(self, session: Session, parent=None):
        super().__init__(parent)
        self.setWindowTitle("Frames to reconstruct from")
        self.setObjectName("framePicker")
        self.list = QtWidgets.QListWidget()
        for f in session.annotated_frames():
            n = len(session.features(f))
            it = QtWidgets.QListWidgetItem(f"frame {f + 1}  ({n} clicks)")
            it.setData(QtCore.Qt.UserRole, int(f))
            it.setFlags(it.flags() | QtCore.Qt.ItemIsUserCheckable)
            it.setCheckState(QtCore.Qt.Checked)
            self.list.addItem(it)
        buttons = QtWidgets.QDialogButtonBox(QtWidgets.QDialogButtonBox.Ok | QtWidgets.QDialogButtonBox.Cancel)
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        lay = QtWidgets.QVBoxLayout(self)
        lay.addWidget(QtWidgets.QLabel(f"{self.list.count()} annotated frames"))
        lay.addWidget(self.list, 1)
        lay.addWidget(buttons)

    def set_all(self, on: bool) -> None:
        for i in range(self.list.count()):
            self.list.item(i).setCheckState(QtCore.Qt.Checked if on else QtCore.Qt.Unchecked)

    def chosen(self) -> list[int]:
        return [self.list.item(i).data(QtCore.Qt.UserRole) for i in range(self.list.count())
                if self.list.item(i).checkState() == QtCore.Qt.Checked]
