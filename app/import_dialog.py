"""File > Import and File > Export, run in a worker with progress and cancel."""

from __future__ import annotations

import os

from PySide6 import QtWidgets

from sonardesk.core.io import export_bag, import_source, list_topics


class ImportDialog(QtWidgets.QDialog):
    def __init__(self, window):
        super().__init__(window)
        self.window = window
        self.setWindowTitle("Import a sonar log")
        form = QtWidgets.QFormLayout(self)
        self.source = QtWidgets.QLineEdit()
        b1 = QtWidgets.QPushButton("Bag file…")
        b2 = QtWidgets.QPushButton("Folder…")
        b1.clicked.connect(self._pick_file)
        b2.clicked.connect(self._pick_dir)
        row = QtWidgets.QHBoxLayout()
        for w in (self.source, b1, b2):
            row.addWidget(w)
        form.addRow("Source", row)
        self.topic = QtWidgets.QComboBox()
        self.nav = QtWidgets.QComboBox()
        form.addRow("Sonar topic", self.topic)
        form.addRow("Navigation topic", self.nav)
        self.fov = QtWidgets.QDoubleSpinBox(maximum=360.0, suffix=" °", specialValueText="detect")
        self.rng = QtWidgets.QDoubleSpinBox(maximum=1000.0, suffix=" m", specialValueText="unknown")
        form.addRow("Fan FOV", self.fov)
        form.addRow("Fan max range", self.rng)
        self.reference = QtWidgets.QCheckBox("Reference frames in place (no copy)")
        form.addRow(self.reference)
        self.out = QtWidgets.QLineEdit()
        form.addRow("New session", self.out)
        bb = QtWidgets.QDialogButtonBox(QtWidgets.QDialogButtonBox.Ok | QtWidgets.QDialogButtonBox.Cancel)
        bb.accepted.connect(self.accept)
        bb.rejected.connect(self.reject)
        form.addRow(bb)
        self.source.editingFinished.connect(self._load_topics)

    def _pick_file(self):
        p, _ = QtWidgets.QFileDialog.getOpenFileName(self, "ROS bag", "", "ROS bags (*.bag *.db3 *.mcap);;All files (*)")
        if p:
            self.source.setText(os.path.dirname(p) if p.endswith((".db3", ".mcap")) else p)
            self._load_topics()

    def _pick_dir(self):
        p = QtWidgets.QFileDialog.getExistingDirectory(self, "Bag folder or fan-image folder")
        if p:
            self.source.setText(p)
            self._load_topics()

    def _load_topics(self):
        self.topic.clear()
        self.nav.clear()
        self.nav.addItem("(none / auto)", None)
        src = self.source.text()
        if not self.out.text() and src:     # into the user's data folder: source folders are often read-only media
            self.out.setText(str(data_folder(self.window) / (os.path.basename(os.path.splitext(src.rstrip("/"))[0])
                                                            + ".sonardesk")))
        try:
            topics = list_topics(src)
        except Exception:
            return   # a folder of images has no topics
        for t in topics:
            if t["role"] == "sonar":
                self.topic.addItem(f"{t['topic']} ({t['type']}, {t['count']})", t["topic"])
            elif t["role"] == "navigation":
                self.nav.addItem(f"{t['topic']} ({t['type']}, {t['count']})", t["topic"])

    def run(self) -> None:
        if self.exec() != QtWidgets.QDialog.Accepted:
            return
        src, out = self.source.text(), self.out.text()
        os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
        if getattr(self.window, "settings", None) is not None:
            self.window.settings.setValue("Import/output_folder", os.path.dirname(os.path.abspath(out)))
        kw = dict(topic=self.topic.currentData(), nav_topic=self.nav.currentData(), fan_fov_deg=self.fov.value() or None,
                  fan_range_m=self.rng.value() or None, reference=self.reference.isChecked())
        w = self.window

        def job(progress):
            report = import_source(src, out, progress=progress, **kw)
            from sonardesk.core.session import Session
            return Session.open(out), report

        def done(result):
            session, report = result
            w.set_session(session)
            if report.get("warnings") or report.get("skipped"):
                QtWidgets.QMessageBox.warning(w, "Import report", "\n".join(
                    [f"{report['frames']} frames imported, {report.get('skipped', 0)} messages skipped."]
                    + [f"• {x}" for x in report.get("warnings", [])]))
        w.run_job(f"Importing {os.path.basename(src)}…", job, done)


def data_folder(window=None):
    """Where new sessions go by default: the folder the user last saved one in, else their documents
    folder's SonarDesk subfolder."""
    from pathlib import Path
    from PySide6 import QtCore
    s = getattr(window, "settings", None)
    last = s.value("Import/output_folder") if s is not None else None
    if last and Path(last).is_dir():
        return Path(last)
    docs = QtCore.QStandardPaths.writableLocation(QtCore.QStandardPaths.DocumentsLocation) or str(Path.home())
    return Path(docs) / "SonarDesk"


def export_session_dialog(window) -> None:
    out = QtWidgets.QFileDialog.getSaveFileName(window, "Export ROS 2 bag (a folder)", "", "ROS 2 bag folder (*)")[0]
    if not out:
        return
    path = str(window.session.path)

    def job(progress):
        from sonardesk.core.session import Session
        with Session.open(path) as s:
            return export_bag(s, out, progress=progress)
    window.run_job("Exporting…", job, lambda r: window.statusBar().showMessage(f"Exported {r['frames']} frames to {out}"))
