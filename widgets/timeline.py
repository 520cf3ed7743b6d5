"""Timeline: play/pause, step, speed, scrub, jump to time, and marks for labelled/proposed/informative frames."""

from __future__ import annotations

import time

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

from sonardesk.core.session import Session
from sonardesk.core.session.ground_truth import GroundTruth
from sonardesk.core.session.playback import SPEEDS, PlaybackClock

MARK_COLORS = {"informative": QtGui.QColor(70, 140, 255), "proposed": QtGui.QColor(255, 160, 40),
               "labelled": QtGui.QColor(60, 210, 90)}


class MarkStrip(QtWidgets.QWidget):
    """A thin strip with one tick per marked frame, three rows (informative, proposed, labelled)."""

    jump = QtCore.Signal(int)

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setMinimumHeight(18)
        self.n = 0
        self.current = 0
        self.marks: dict[str, np.ndarray] = {}
        self.setToolTip("blue: informative (ground truth or score), orange: proposed, green: labelled")

    def set_marks(self, n: int, marks: dict[str, np.ndarray]) -> None:
        self.n, self.marks = n, marks
        self.update()

    def set_current(self, i: int) -> None:
        self.current = i
        self.update()

    def paintEvent(self, ev) -> None:
        p = QtGui.QPainter(self)
        p.fillRect(self.rect(), QtGui.QColor(30, 30, 34))
        if self.n <= 0:
            return
        w, h = self.width(), self.height()
        rows = list(MARK_COLORS)
        rh = h / len(rows)
        for k, name in enumerate(rows):
            idx = self.marks.get(name)
            if idx is None or idx.size == 0:
                continue
            p.setPen(MARK_COLORS[name])
            xs = np.unique((idx.astype(np.float64) / max(self.n - 1, 1) * (w - 1)).astype(int))
            for x in xs:
                p.drawLine(int(x), int(k * rh), int(x), int((k + 1) * rh) - 1)
        p.setPen(QtGui.QPen(QtGui.QColor(255, 255, 255), 2))
        cx = int(self.current / max(self.n - 1, 1) * (w - 1))
        p.drawLine(cx, 0, cx, h)

    def mousePressEvent(self, ev) -> None:
        if self.n:
            self.jump.emit(int(round(ev.position().x() / max(self.width() - 1, 1) * (self.n - 1))))


class Timeline(QtWidgets.QWidget):
    def __init__(self, session: Session | None = None, parent=None):
        super().__init__(parent)
        self.session: Session | None = None
        self.clock: PlaybackClock | None = None
        self.timer = QtCore.QTimer(self)
        self.timer.setTimerType(QtCore.Qt.PreciseTimer)
        self.timer.timeout.connect(self._tick)
        self._pending: int | None = None

        st = self.style()
        self.play_btn = QtWidgets.QToolButton()
        self.play_btn.setIcon(st.standardIcon(QtWidgets.QStyle.SP_MediaPlay))
        self.play_btn.setToolTip("Play/pause (Space)")
        self.back_btn = QtWidgets.QToolButton()
        self.back_btn.setIcon(st.standardIcon(QtWidgets.QStyle.SP_MediaSeekBackward))
        self.back_btn.setToolTip("Previous frame (Left)")
        self.fwd_btn = QtWidgets.QToolButton()
        self.fwd_btn.setIcon(st.standardIcon(QtWidgets.QStyle.SP_MediaSeekForward))
        self.fwd_btn.setToolTip("Next frame (Right)")
        self.speed_box = QtWidgets.QComboBox()
        for s in SPEEDS:
            self.speed_box.addItem(f"{s:g}×", s)
        self.speed_box.setCurrentIndex(SPEEDS.index(1.0))
        self.speed_box.setToolTip("Playback speed (1× = the sonar's own rate)")
        self.slider = QtWidgets.QSlider(QtCore.Qt.Horizontal)
        self.slider.setObjectName("scrub")
        self.time_label = QtWidgets.QLabel("no session")
        self.time_label.setMinimumWidth(260)
        self.jump_box = QtWidgets.QDoubleSpinBox()
        self.jump_box.setSuffix(" s")
        self.jump_box.setDecimals(2)
        self.jump_box.setToolTip("Jump to time (s from start)")
        self.jump_box.setKeyboardTracking(False)
        self.marks = MarkStrip()

        row = QtWidgets.QHBoxLayout()
        for w in (self.back_btn, self.play_btn, self.fwd_btn, self.speed_box):
            row.addWidget(w)
        row.addWidget(self.slider, 1)
        row.addWidget(self.time_label)
        row.addWidget(QtWidgets.QLabel("Go to"))
        row.addWidget(self.jump_box)
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(4, 2, 4, 2)
        lay.addLayout(row)
        lay.addWidget(self.marks)

        self.play_btn.clicked.connect(self.toggle_play)
        self.back_btn.clicked.connect(lambda: self.step(-1))
        self.fwd_btn.clicked.connect(lambda: self.step(1))
        self.speed_box.currentIndexChanged.connect(self._speed_changed)
        self.slider.valueChanged.connect(self._scrubbed)
        self.jump_box.valueChanged.connect(self.jump_to_time)
        self.marks.jump.connect(lambda i: self._set_index(i))
        self._apply = QtCore.QTimer(self, singleShot=True, interval=0, timeout=self._apply_pending)
        self._marks_timer = QtCore.QTimer(self, singleShot=True, interval=400, timeout=self.refresh_marks)
        self.set_session(session)

    # --- session ---------------------------------------------------------------------
    def set_session(self, session: Session | None) -> None:
        self.pause()
        if self.session is not None:
            ev = self.session.events
            ev.current_frame.disconnect(self._on_frame)
            for sig in (ev.frame_labels_changed, ev.features_changed, ev.proposals_changed, ev.segment_labels_changed):
                sig.disconnect(self.refresh_marks)
            ev.scores_changed.disconnect(self._marks_later)
            ev.frames_appended.disconnect(self._on_appended)
        self.session = session
        self.jump_box.blockSignals(True)
        self.jump_box.setValue(0.0)               # Go to starts fresh with every session
        self.jump_box.blockSignals(False)
        enabled = session is not None and len(session) > 0
        for w in (self.play_btn, self.back_btn, self.fwd_btn, self.slider, self.jump_box, self.speed_box):
            w.setEnabled(enabled)
        if session is None:
            self.time_label.setText("no session")
            self.marks.set_marks(0, {})
            return
        ev = session.events
        ev.current_frame.connect(self._on_frame)
        for sig in (ev.frame_labels_changed, ev.features_changed, ev.proposals_changed, ev.segment_labels_changed):
            sig.connect(self.refresh_marks)
        ev.scores_changed.connect(self._marks_later)
        ev.frames_appended.connect(self._on_appended)
        self.clock = PlaybackClock(session.frames.timestamps, self.speed)
        self._on_appended(len(session))
        self.refresh_marks()
        self._on_frame(session.current_index)

    def _on_appended(self, n: int) -> None:
        self.slider.blockSignals(True)
        self.slider.setRange(0, max(n - 1, 0))
        self.slider.blockSignals(False)
        if self.clock is not None and self.session is not None:
            self.clock.t = self.session.frames.timestamps
        t = self.session.frames.timestamps if self.session is not None else np.zeros(0)
        self.jump_box.setRange(0.0, float((t[-1] - t[0]) * 1e-9) if t.size > 1 else 0.0)

    def _marks_later(self, *_) -> None:
        if not self._marks_timer.isActive():    # restarting it at every score write would starve it
            self._marks_timer.start()

    def refresh_marks(self, *_) -> None:
        s = self.session
        if s is None:
            return
        t0 = time.perf_counter()
        n = len(s)
        marks = {"labelled": np.array(sorted(set(s.frame_labels()) | set(s.annotated_frames())), dtype=np.int64)}
        prop = [p.frame_idx for p in s.proposals()]
        marks["proposed"] = np.array(prop, dtype=np.int64)
        gt = GroundTruth(s)
        if gt:
            marks["informative"] = np.flatnonzero(gt.informative() == 1)
        else:
            models = s.score_models()
            if models:
                marks["informative"] = s.frames_scored_at_least(models[-1], 0.5)
        self.marks.set_marks(n, marks)
        # never more than about 5 % of the GUI thread, however long the dive has grown
        self._marks_timer.setInterval(max(400, int(20 * (time.perf_counter() - t0) * 1e3)))

    # --- playback --------------------------------------------------------------------
    @property
    def speed(self) -> float:
        return float(self.speed_box.currentData() or 1.0)

    @property
    def playing(self) -> bool:
        return self.timer.isActive()

    def toggle_play(self) -> None:
        self.pause() if self.playing else self.play()

    def play(self) -> None:
        s = self.session
        if s is None or len(s) < 2 or self.clock is None:
            return
        if s.current_index >= len(s) - 1:
            s.current_index = 0
        self.clock.speed = self.speed
        self.clock.start(s.current_index)
        self.timer.start(int(self.clock.interval_ms()))
        self.play_btn.setIcon(self.style().standardIcon(QtWidgets.QStyle.SP_MediaPause))

    def pause(self) -> None:
        self.timer.stop()
        if self.clock is not None:
            self.clock.stop()
        self.play_btn.setIcon(self.style().standardIcon(QtWidgets.QStyle.SP_MediaPlay))

    def _tick(self) -> None:
        s = self.session
        if s is None or self.clock is None:
            return self.pause()
        i = self.clock.frame_due()
        if i != s.current_index:
            s.current_index = i
        if self.clock.at_end:
            self.pause()

    def _speed_changed(self, _=None) -> None:
        if self.clock is not None and self.session is not None:
            self.clock.set_speed(self.speed, self.session.current_index)
            if self.playing:
                self.timer.start(int(self.clock.interval_ms()))

    def step(self, k: int) -> None:
        self.pause()
        if self.session is not None:
            self.session.current_index = self.session.current_index + k

    def jump_to_time(self, seconds: float) -> None:
        s = self.session
        if s is None or not len(s):
            return
        t = s.frames.timestamps
        self._set_index(s.frames.index_at(int(t[0] + seconds * 1e9)))

    # --- scrubbing: coalesce slider moves so a long session stays responsive ----------
    def _scrubbed(self, v: int) -> None:
        self._pending = v
        self._apply.start()

    def _apply_pending(self) -> None:
        if self._pending is not None:
            self._set_index(self._pending)
            self._pending = None

    def _set_index(self, i: int) -> None:
        if self.session is not None:
            self.session.current_index = i

    def _on_frame(self, i: int) -> None:
        s = self.session
        self.slider.blockSignals(True)
        self.slider.setValue(i)
        self.slider.blockSignals(False)
        self.marks.set_current(i)
        t = s.frames.timestamps
        if t.size:
            now = (t[i] - t[0]) * 1e-9
            total = (t[-1] - t[0]) * 1e-9
            self.time_label.setText(f"t {now:7.2f} s / {total:.2f} s   frame {i + 1}/{t.size}")
