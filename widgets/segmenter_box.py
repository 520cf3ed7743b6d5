"""Which segmenter the session uses: the paper's peak rule or a learned segmenter trained from the
session's object masks. Choosing one is a session setting (core/segments/segmenters.py); the panel that
holds this box re-segments the current frame when it changes."""

from __future__ import annotations

from PySide6 import QtCore, QtWidgets

from sonardesk.core.errors import InputError
from sonardesk.core.segments.learned import KIND
from sonardesk.core.segments.segmenters import choose, chosen
from sonardesk.core.session import Session


class SegmenterBox(QtWidgets.QWidget):
    changed = QtCore.Signal()               # the session's segmenter was changed here
    train_requested = QtCore.Signal()       # the app trains one in a worker

    def __init__(self, parent=None):
        super().__init__(parent)
        self.session: Session | None = None
        self.combo = QtWidgets.QComboBox(objectName="segmenterChoice")
        self.combo.setToolTip("Peak rule: the paper's intensity-peak segmentation with the parameters below.\n"
                              "Learned: a U-Net trained from this session's per-pixel object masks.")
        self.train_btn = QtWidgets.QPushButton("Train from masks…", objectName="trainSegmenter")
        self.train_btn.setToolTip("Train a learned segmenter on the frames that carry object masks "
                                  "(imported masks or the simulator's truth); the later frames check it")
        self.train_btn.clicked.connect(self.train_requested.emit)
        lay = QtWidgets.QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(QtWidgets.QLabel("Segmenter"))
        lay.addWidget(self.combo, 1)
        lay.addWidget(self.train_btn)
        self._filling = False
        self.combo.currentIndexChanged.connect(self._picked)

    def set_session(self, session: Session | None) -> None:
        if self.session is not None:
            self.session.events.models_changed.disconnect(self.refresh)
        self.session = session
        if session is not None:
            session.events.models_changed.connect(self.refresh)
        self.refresh()

    def refresh(self) -> None:
        self._filling = True
        self.combo.clear()
        s = self.session
        self.setEnabled(s is not None)
        if s is not None:
            self.combo.addItem("Peak rule (paper)", None)
            for m in reversed(s.models(KIND)):
                p = m.params
                span = (p.get("trained_on") or {}).get("train_frames")
                where = f", frames {span[0] + 1}-{span[1] + 1}" if span else ""
                self.combo.addItem(f"Learned #{m.id} (p > {p.get('threshold', 0.5):.2f}{where})", m.id)
            c = chosen(s)
            k = self.combo.findData(c.get("model_id")) if c.get("kind") == "learned" else 0
            self.combo.setCurrentIndex(max(k, 0))
        self._filling = False

    def _picked(self, _i: int) -> None:
        if self._filling or self.session is None:
            return
        mid = self.combo.currentData()
        try:
            choose(self.session, "peak" if mid is None else "learned", mid)
        except InputError as e:
            QtWidgets.QMessageBox.warning(self, "Segmenter", str(e))
            return self.refresh()
        self.changed.emit()
