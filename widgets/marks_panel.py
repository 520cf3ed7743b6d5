"""The list of target marks: name and note edited in place (undoable), jump to the ping a mark was
dropped on, delete, export as CSV or GeoJSON. Follows session.events.marks_changed."""

from __future__ import annotations

import math

from PySide6 import QtCore, QtWidgets

from sonardesk.core.session import DeleteMark, EditMark, Session
from sonardesk.core.session.marks import write_marks

COLUMNS = ("Name", "Ping", "Range m", "Bearing °", "North m", "East m", "Depth m", "Note")


class MarksPanel(QtWidgets.QWidget):
    """Also the measure tool's settings (D toggles it): what a click pair measures and the altitude used
    for heights from shadows; the window hands them to the measure overlay."""

    measure_mode_changed = QtCore.Signal(str)
    altitude_changed = QtCore.Signal(float)

    def __init__(self, parent=None):
        super().__init__(parent)
        from .pilot_tools import MEASURE_MODES
        self.measure_mode = QtWidgets.QComboBox()
        self.measure_mode.addItems(MEASURE_MODES)
        self.altitude = QtWidgets.QDoubleSpinBox(minimum=0.1, maximum=500.0, value=2.0, decimals=1, suffix=" m")
        self.altitude.setToolTip("the sonar's height above the seabed, for heights from shadows")
        self.measure_mode.currentTextChanged.connect(self.measure_mode_changed)
        self.altitude.valueChanged.connect(self.altitude_changed)
        self.session: Session | None = None
        self.table = QtWidgets.QTableWidget(0, len(COLUMNS))
        self.table.setHorizontalHeaderLabels(COLUMNS)
        self.table.verticalHeader().setVisible(False)
        self.table.setSelectionBehavior(QtWidgets.QAbstractItemView.SelectRows)
        self.table.horizontalHeader().setStretchLastSection(True)
        self.info = QtWidgets.QLabel("M drops a mark at the cursor.")
        self.info.setWordWrap(True)
        self.jump_btn = QtWidgets.QPushButton("Go to ping")
        self.delete_btn = QtWidgets.QPushButton("Delete")
        self.export_btn = QtWidgets.QPushButton("Export…")
        bar = QtWidgets.QHBoxLayout()
        for b in (self.jump_btn, self.delete_btn, self.export_btn):
            bar.addWidget(b)
        lay = QtWidgets.QVBoxLayout(self)
        meas = QtWidgets.QHBoxLayout()
        for w in (QtWidgets.QLabel("Measure (D)"), self.measure_mode, QtWidgets.QLabel("altitude"), self.altitude):
            meas.addWidget(w)
        meas.addStretch(1)
        lay.addLayout(meas)
        lay.addWidget(self.table, 1)
        lay.addLayout(bar)
        lay.addWidget(self.info)
        self._ids: list[int] = []
        self._filling = False
        self.table.itemChanged.connect(self._edited)
        self.table.cellDoubleClicked.connect(lambda row, col: col not in (0, 7) and self.jump(row))
        self.jump_btn.clicked.connect(lambda: self.jump(self.table.currentRow()))
        self.delete_btn.clicked.connect(self.delete_selected)
        self.export_btn.clicked.connect(self.export_dialog)

    def set_session(self, session: Session | None) -> None:
        if self.session is not None:
            self.session.events.marks_changed.disconnect(self.refresh)
        self.session = session
        if session is not None:
            session.events.marks_changed.connect(self.refresh)
        self.refresh()

    def refresh(self) -> None:
        self._filling = True
        marks = self.session.marks() if self.session is not None else []
        self._ids = [m.id for m in marks]
        self.table.setRowCount(len(marks))
        for row, m in enumerate(marks):
            vals = (m.name, str(m.frame_idx + 1), f"{m.r:.2f}", f"{math.degrees(m.theta):+.1f}",
                    *(("—",) * 3 if m.xyz is None else (f"{m.xyz[0]:.2f}", f"{m.xyz[1]:.2f}", f"{m.xyz[2]:.2f}")), m.note)
            for col, v in enumerate(vals):
                it = QtWidgets.QTableWidgetItem(v)
                if col not in (0, 7):
                    it.setFlags(it.flags() & ~QtCore.Qt.ItemIsEditable)
                self.table.setItem(row, col, it)
        self.info.setText(f"{len(marks)} marks. M drops a mark at the cursor; double-click a row to go to its ping."
                          if marks else "M drops a mark at the cursor.")
        self._filling = False

    def _edited(self, item: QtWidgets.QTableWidgetItem) -> None:
        if self._filling or self.session is None or item.column() not in (0, 7):
            return
        row = item.row()
        name, note = self.table.item(row, 0).text().strip(), self.table.item(row, 7).text()
        if name:
            self.session.commands.push(EditMark(self._ids[row], name, note))
        else:
            self.refresh()

    def jump(self, row: int) -> None:
        if self.session is None or not 0 <= row < len(self._ids):
            return
        m = next(m for m in self.session.marks() if m.id == self._ids[row])
        self.session.current_index = m.frame_idx

    def delete_selected(self) -> None:
        row = self.table.currentRow()
        if self.session is not None and 0 <= row < len(self._ids):
            self.session.commands.push(DeleteMark(self._ids[row]))

    def export(self, path: str) -> str:
        fmt = write_marks(self.session.marks(), path)
        self.info.setText(f"{len(self._ids)} marks written to {path} ({fmt})")
        return fmt

    def export_dialog(self) -> None:
        if self.session is None:
            return
        path, _ = QtWidgets.QFileDialog.getSaveFileName(self, "Export marks", str(self.session.path.with_suffix(".csv")),
                                                        "CSV (*.csv);;GeoJSON (*.geojson)")
        if path:
            try:
                self.export(path)
            except (OSError, ValueError) as e:
                self.info.setText(f"not written: {e}")
