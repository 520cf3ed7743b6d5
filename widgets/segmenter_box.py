"""Which segmenter the session uses: the paper's peak rule or a learned segmenter trained from the
session's object masks, or from the segments the operator labelled where a session has no masks (real
sonar seldom does). Choosing one is a session setting (core/segments/segmenters.py); the panel that
holds this box re-segments the current frame when it changes."""

from __future__ import annotations

import textwrap

from PySide6 import QtCore, QtWidgets

from sonardesk.core.errors import InputError
from sonardesk.core.segments.learned import KIND
from sonardesk.core.segments.namer_origin import namer_mismatch
from sonardesk.core.segments.segmenters import choose, chosen, labelled_frames, masked_frames
from sonardesk.core.session import Session


class SegmenterBox(QtWidgets.QWidget):
    changed = QtCore.Signal()               # the session's segmenter was changed here
    train_requested = QtCore.Signal(str)    # the app trains one in a worker, from "masks" or "labels"
    retrain_namer = QtCore.Signal()         # the app trains the CNN namer again, on the segments made now

    def __init__(self, parent=None):
        super().__init__(parent)
        self.session: Session | None = None
        self.combo = QtWidgets.QComboBox(objectName="segmenterChoice")
        self.combo.setToolTip("Peak rule: the paper's intensity-peak segmentation with the parameters below.\n"
                              "Learned: a U-Net trained from this session's per-pixel object masks.")
        self.train_btn = QtWidgets.QToolButton(objectName="trainSegmenter", text="Train…")
        self.train_btn.setPopupMode(QtWidgets.QToolButton.ToolButtonPopupMode.MenuButtonPopup)
        self.train_btn.setToolTip("Train a learned segmenter on the frames that carry object masks (imported "
                                  "masks or the simulator's truth), or where there are none on the frames whose "
                                  "segments you labelled; the later frames check it. The arrow chooses which.")
        menu = QtWidgets.QMenu(self.train_btn)
        self.masks_action = menu.addAction("From object masks…", lambda: self.train_requested.emit("masks"))
        self.labels_action = menu.addAction("From labelled segments…", lambda: self.train_requested.emit("labels"))
        self.labels_action.setToolTip("A labelled segment's pixels are objects, the rest of its frame background: "
                                      "label every object of a frame you label. Outlines teach best: draw round "
                                      "objects (O) and redraw segments that leak or fall short (Shift+O). A split "
                                      "(K) suits two objects that touch: a part covering only some of its object "
                                      "teaches the rest as background")
        menu.setToolTipsVisible(True)
        menu.aboutToShow.connect(self._count_training_frames)
        self.train_btn.setMenu(menu)
        self.train_btn.clicked.connect(lambda: self.train_requested.emit(self.default_source()))
        # the CNN namer learned from other segments than those made now (namer_origin.py): say so, offer the fix.
        # Wrapped by hand: a word-wrapping label (height for width) makes the panel's scroll area lay it out short
        self.namer_warning = QtWidgets.QLabel(objectName="namerWarning")
        self.namer_warning.setStyleSheet("color: #d08a00")
        self.retrain_btn = QtWidgets.QPushButton("Train the CNN namer again", objectName="retrainNamer")
        self.retrain_btn.clicked.connect(self.retrain_namer.emit)
        outer = QtWidgets.QVBoxLayout(self)
        outer.setContentsMargins(0, 0, 0, 0)
        lay = QtWidgets.QHBoxLayout()
        lay.addWidget(QtWidgets.QLabel("Segmenter"))
        lay.addWidget(self.combo, 1)
        lay.addWidget(self.train_btn)
        outer.addLayout(lay)
        outer.addWidget(self.namer_warning)
        warn = QtWidgets.QHBoxLayout()
        warn.addStretch(1)
        warn.addWidget(self.retrain_btn)
        outer.addLayout(warn)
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
        self.check_namer()

    def check_namer(self) -> None:
        stale = namer_mismatch(self.session) if self.session is not None else None
        self.namer_warning.setText(textwrap.fill(stale or "", 64))
        self.namer_warning.setToolTip(stale or "")
        self.namer_warning.setVisible(bool(stale))
        self.retrain_btn.setVisible(bool(stale))

    def default_source(self) -> str:
        """Masks where the session has them (they mark every object); otherwise the operator's labels."""
        return "masks" if self.session is not None and len(masked_frames(self.session)) >= 2 else "labels"

    def _count_training_frames(self) -> None:
        """The menu says how many frames each source offers; a source with fewer than 2 is greyed."""
        s = self.session
        if s is None:
            return
        for action, what, n in ((self.masks_action, "object masks", len(masked_frames(s))),
                                (self.labels_action, "labelled segments", len(labelled_frames(s)))):
            action.setText(f"From {what} ({n} frame{'s' if n != 1 else ''})…")
            action.setEnabled(n >= 2)

    def _picked(self, _i: int) -> None:
        if self._filling or self.session is None:
            return
        mid = self.combo.currentData()
        try:
            choose(self.session, "peak" if mid is None else "learned", mid)
        except InputError as e:
            QtWidgets.QMessageBox.warning(self, "Segmenter", str(e))
            return self.refresh()
        self.check_namer()
        self.changed.emit()
