"""The campaign view: the sessions of a folder with their frame counts, segmented and scored frames,
labels and annotated frames (read off the GUI thread); double-click opens one. What `sonardesk batch
status` prints, for the labelling team's lead."""

from __future__ import annotations

from pathlib import Path

from PySide6 import QtCore, QtWidgets

from .background import BackgroundCall


class CampaignView(QtWidgets.QDialog):
    open_requested = QtCore.Signal(str)
    COLUMNS = ["session", "frames", "segmented", "scored", "labels", "annotated frames", "sonar / problem"]

    def __init__(self, folder: str | Path, parent=None):
        super().__init__(parent)
        self.setObjectName("campaignView")
        self.folder = Path(folder)
        self.setWindowTitle(f"Campaign — {self.folder}")
        self.table = QtWidgets.QTableWidget(0, len(self.COLUMNS))
        self.table.setHorizontalHeaderLabels(self.COLUMNS)
        self.table.setEditTriggers(QtWidgets.QAbstractItemView.NoEditTriggers)
        self.table.setSelectionBehavior(QtWidgets.QAbstractItemView.SelectRows)
        self.table.horizontalHeader().setSectionResizeMode(QtWidgets.QHeaderView.ResizeToContents)
        self.table.cellDoubleClicked.connect(self._open)
        self.info = QtWidgets.QLabel("reading the sessions…")
        lay = QtWidgets.QVBoxLayout(self)
        lay.addWidget(self.info)
        lay.addWidget(self.table, 1)
        self.resize(900, 420)
        self.call = BackgroundCall(self)
        self.rows: list[dict] = []
        self.refresh()

    def refresh(self) -> None:
        from sonardesk.core.batch import campaign_status
        paths = sorted(str(p) for p in self.folder.glob("*.sonardesk"))
        self.call.call(lambda: campaign_status(paths), self._show)

    def _show(self, rows) -> None:
        if isinstance(rows, Exception):
            self.info.setText(str(rows))
            return
        self.rows = rows
        self.table.setRowCount(len(rows))
        for r, d in enumerate(rows):
            scored = max(d.get("scored", {}).values(), default=0) if "error" not in d else ""
            vals = [Path(d["path"]).name, d.get("frames", ""), d.get("segmented", ""), scored, d.get("labels", ""),
                    d.get("annotated_frames", ""), d.get("error") or d.get("sonar", "")]
            for c, v in enumerate(vals):
                self.table.setItem(r, c, QtWidgets.QTableWidgetItem(str(v)))
        bad = sum("error" in d for d in rows)
        self.info.setText(f"{len(rows)} sessions, {sum(d.get('frames', 0) for d in rows):,} frames"
                          + (f"; {bad} cannot be read" if bad else "") + " — double-click to open")

    def _open(self, row: int, _col: int) -> None:
        d = self.rows[row]
        if "error" not in d:
            self.open_requested.emit(d["path"])
            self.accept()
