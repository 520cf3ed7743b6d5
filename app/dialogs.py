"""Small dialogs of the File menu."""

from __future__ import annotations

from PySide6 import QtWidgets

from sonardesk.core.sim import SCENARIOS


class SimulateDialog(QtWidgets.QDialog):
    """New session from the simulator: scenario, seed, size, where to save."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setWindowTitle("New simulated session")
        form = QtWidgets.QFormLayout(self)
        self.scenario = QtWidgets.QComboBox()
        for k, sc in SCENARIOS.items():
            self.scenario.addItem(k, k)
            self.scenario.setItemData(self.scenario.count() - 1, sc.description, 3)  # tooltip role
        self.seed = QtWidgets.QSpinBox(maximum=2**31 - 1)
        self.frames = QtWidgets.QSpinBox(minimum=2, maximum=1_000_000, value=200)
        self.beams = QtWidgets.QSpinBox(minimum=8, maximum=2048, value=256)
        self.bins = QtWidgets.QSpinBox(minimum=16, maximum=8192, value=400)
        self.path = QtWidgets.QLineEdit()
        browse = QtWidgets.QPushButton("…")
        browse.clicked.connect(self._browse)
        row = QtWidgets.QHBoxLayout()
        row.addWidget(self.path, 1)
        row.addWidget(browse)
        for label, w in (("Scenario", self.scenario), ("Seed", self.seed), ("Frames", self.frames), ("Beams", self.beams),
                         ("Bins", self.bins)):
            form.addRow(label, w)
        form.addRow("Save as", row)
        bb = QtWidgets.QDialogButtonBox(QtWidgets.QDialogButtonBox.Ok | QtWidgets.QDialogButtonBox.Cancel)
        bb.accepted.connect(self.accept)
        bb.rejected.connect(self.reject)
        form.addRow(bb)

    def _browse(self) -> None:
        p, _ = QtWidgets.QFileDialog.getSaveFileName(self, "Save session", "", "SonarDesk session (*.sonardesk)")
        if p:
            self.path.setText(p if p.endswith(".sonardesk") else p + ".sonardesk")

    def values(self) -> dict:
        return dict(name=self.scenario.currentData(), seed=self.seed.value(), frames=self.frames.value(),
                    beams=self.beams.value(), bins=self.bins.value(), out=self.path.text())
