"""The proposal queue panel: policy and thresholds, candidates with thumbnails and scores, the frame
proposed now, progress towards N_thresh, why proposing stopped, and the precision-recall curve (Fig. 5)."""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

import cv2
import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtGui, QtWidgets

from sonardesk.core.informative import weights as weights_choice
from sonardesk.core.proposal.policy import POLICIES, make_policy
from sonardesk.core.proposal.queue_defaults import QueueDefaults, queue_defaults
from sonardesk.core.proposal.view_policy import SessionViews
from sonardesk.core.session import ProposeFrame, ResolveProposal, Session
from sonardesk.core.session.ground_truth import GroundTruth

from .labels import frame_label


def thumbnail(intensity: np.ndarray, size: int = 64) -> QtGui.QPixmap:
    a = np.log1p(intensity.astype(np.float32))
    a = cv2.resize(a, (size, size), interpolation=cv2.INTER_AREA)
    a = np.clip((a - a.min()) / (np.ptp(a) + 1e-6) * 255, 0, 255).astype(np.uint8)[::-1].copy()
    img = QtGui.QImage(a.data, size, size, size, QtGui.QImage.Format_Grayscale8).copy()
    return QtGui.QPixmap.fromImage(img)


def _queue_defaults() -> QueueDefaults:
    try:
        return queue_defaults()
    except (OSError, ValueError):          # a damaged resource (InputError) must not keep the window from opening
        return QueueDefaults(0.99, 1, "paper")


class ProposalPanel(QtWidgets.QWidget):
    score_requested = QtCore.Signal()
    train_requested = QtCore.Signal()
    _scored = QtCore.Signal(int, float)      # from the live scorer's thread, delivered on the GUI thread
    _scores_stored = QtCore.Signal(object, str)   # (session, model key) from the score writer's thread

    def __init__(self, session: Session | None = None, annotator=None, parent=None):
        super().__init__(parent)
        self.session: Session | None = None
        self.annotator = annotator
        self.policy = None
        self.current = None
        self.policy_box = QtWidgets.QComboBox()
        self.policy_box.addItems(list(POLICIES))
        self.policy_box.setItemData(POLICIES.index("atrous-views"), "the atrous candidates; once a frame is annotated, the one whose view best "
                                       "triangulates what was clicked", QtCore.Qt.ToolTipRole)
        self.policy_box.setItemData(POLICIES.index("atrous"), "the paper's: the candidate of highest n_info", QtCore.Qt.ToolTipRole)
        self.policy_box.setCurrentText("atrous-views")     # lower shape and absolute error in Table III (issue 13)
        qd = _queue_defaults()
        self.t_info = QtWidgets.QDoubleSpinBox(minimum=0.0, maximum=1.0, decimals=3, singleStep=0.01, value=qd.t_info)
        self.t_info.setToolTip("the chosen network's threshold (the bundled one's was chosen with Persist by playing "
                               "the queue on dives it never saw, tools/tune_queue.py); the paper uses 0.99")
        self.persist = QtWidgets.QSpinBox(minimum=1, maximum=20, suffix=" frames", value=qd.persist)
        self.persist.setToolTip("a frame is a candidate only when this many frames up to it all reach T_info: an "
                                "object stays in view, clutter lit by one ping does not (1: the paper's rule)")
        self.t_motion = QtWidgets.QDoubleSpinBox(minimum=0.0, maximum=60.0, suffix=" s", value=2.0)
        self.n_thresh = QtWidgets.QSpinBox(minimum=1, maximum=100, value=5)
        self.network_box = QtWidgets.QComboBox()
        self.network_box.setToolTip("The network whose scores the queue uses and which scores new frames: the "
                                    "bundled weights or weights trained in this session (name and hash)")
        self.network_box.activated.connect(self._network_chosen)
        form = QtWidgets.QFormLayout()
        form.addRow("Network", self.network_box)
        form.addRow("Policy", self.policy_box)
        form.addRow("T_info", self.t_info)
        form.addRow("Persist", self.persist)
        form.addRow("T_motion", self.t_motion)
        form.addRow("N_thresh", self.n_thresh)
        self.reset_btn = QtWidgets.QPushButton("Start queue")
        self.reset_btn.clicked.connect(self.reset)
        self.ready_btn = QtWidgets.QPushButton("Ready: propose a frame")
        self.ready_btn.clicked.connect(self.ready)
        self.score_btn = QtWidgets.QPushButton("Score session")
        self.score_btn.clicked.connect(self.score_requested.emit)
        self.train_btn = QtWidgets.QPushButton("Train network…")
        self.train_btn.clicked.connect(self.train_requested.emit)
        self.candidates = QtWidgets.QListWidget()
        self.candidates.setIconSize(QtCore.QSize(48, 48))
        self.current_label = QtWidgets.QLabel("no proposal")
        self.progress = QtWidgets.QProgressBar()
        self.stop_label = QtWidgets.QLabel("")
        self.recon_label = QtWidgets.QLabel("reconstruction: accept annotated frames to start it")
        self.recon_label.setObjectName("reconLabel")
        self.recon_label.setWordWrap(True)
        self.pr = pg.PlotWidget()
        self.pr.setLabel("bottom", "recall")
        self.pr.setLabel("left", "precision")
        self.pr.setMaximumHeight(200)
        lay = QtWidgets.QVBoxLayout(self)
        lay.addLayout(form)
        row = QtWidgets.QHBoxLayout()
        for w in (self.reset_btn, self.ready_btn, self.score_btn, self.train_btn):
            row.addWidget(w)
        lay.addLayout(row)
        lay.addWidget(QtWidgets.QLabel("Candidates"))
        lay.addWidget(self.candidates, 1)
        lay.addWidget(self.current_label)
        lay.addWidget(self.progress)
        lay.addWidget(self.stop_label)
        lay.addWidget(self.recon_label)
        lay.addWidget(QtWidgets.QLabel("Precision-recall on labelled frames (pick T_info)"))
        lay.addWidget(self.pr)
        self.live = None                  # the live scorer's child process, made when unscored frames arrive
        self.live_box = QtWidgets.QCheckBox("Score unscored frames live (drops frames if behind)")
        self.live_box.setChecked(True)
        lay.insertWidget(2, self.live_box)
        self.live_status = QtWidgets.QLabel("")        # what the live scorer is doing, twice a second
        self.live_status.setObjectName("liveScorerStatus")
        self.live_status.setWordWrap(True)
        lay.insertWidget(3, self.live_status)
        self._status_timer = QtCore.QTimer(self, interval=500, timeout=self._show_live_status)
        self._scored.connect(self._on_live_score)
        self.network = None
        self.live_weights = None          # the WeightsId the live scores are stored under
        self._pr_timer = QtCore.QTimer(self, singleShot=True, interval=500, timeout=self.draw_pr)
        # live scores are stored in one transaction every half second, not one per ping, and on a thread of
        # their own: each write waits its turn behind the recorder's (behind the disk, when it is slow), and
        # 20 of them a second on the GUI thread made the display late
        self._pending_scores: list[tuple[int, float]] = []
        self._score_flush = QtCore.QTimer(self, singleShot=True, interval=500, timeout=self.flush_scores)
        self._score_writer = ThreadPoolExecutor(1, thread_name_prefix="live-scores")
        self._score_write = None
        self._scores_stored.connect(self._on_scores_stored)
        if annotator is not None:
            annotator.accepted.connect(lambda f, n: self._done(True))
            annotator.skipped.connect(lambda f: self._done(False))
        self.set_session(session)

    def set_session(self, session: Session | None) -> None:
        self.close_live()
        if self.session is not None:
            self.session.events.current_frame.disconnect(self._on_frame)
            self.session.events.scores_changed.disconnect(self._scores_changed)
            self.session.events.models_changed.disconnect(self._refresh_networks)
        self.session = session
        if self.annotator is not None:
            self.annotator.set_session(session)
        if session is not None:
            session.events.current_frame.connect(self._on_frame)
            session.events.scores_changed.connect(self._scores_changed)
            session.events.models_changed.connect(self._refresh_networks)
        self._refresh_networks()
        self.reset()
        self.policy = None          # the queue (and live scoring) runs once the operator starts it
        self.current_label.setText("press Start queue to follow the incoming frames")
        self.draw_pr()

    def _scores_changed(self, _model: str) -> None:
        if not self._pr_timer.isActive():   # coalesce: live scoring stores scores twice a second
            self._pr_timer.start()

    # --- which network ------------------------------------------------------------------------------
    def _refresh_networks(self) -> None:
        before = self.network.id.key if self.network is not None else None
        self.network_box.blockSignals(True)
        self.network_box.clear()
        self.network = None
        s = self.session
        if s is not None:
            try:
                cs, self.network = weights_choice.choices(s), weights_choice.chosen(s)
            except (OSError, ValueError):
                cs = []
            for c in cs:
                n = s.scored_count(c.id)
                self.network_box.addItem(f"{c.label} — {n} frames scored", c)
                if self.network is not None and c.id == self.network.id:
                    self.network_box.setCurrentIndex(self.network_box.count() - 1)
        self.network_box.blockSignals(False)
        if self.network is not None and self.network.id.key != before:
            self._follow_network()

    def _follow_network(self) -> None:
        """T_info and Persist belong to a network (queue_defaults): a new choice brings its own pair; the
        operator's own values stay until the network changes."""
        try:
            qd = weights_choice.queue_pair(self.session, self.network)
        except (OSError, ValueError):
            qd = QueueDefaults(0.99, 1, "paper")
        self.t_info.setValue(qd.t_info)
        self.persist.setValue(qd.persist)
        why = {"tuned": "chosen with Persist by playing the queue on dives it never saw (tools/tune_queue.py)",
               "weights": "the network's own suggested threshold", "paper": "the paper's value"}[qd.source]
        self.t_info.setToolTip(f"{qd.t_info:.3f} for {self.network.label}: {why}; the paper uses 0.99")

    def _network_chosen(self, i: int) -> None:
        c = self.network_box.itemData(i)
        if c is None or self.session is None:
            return
        self.close_live()                   # the live scorer follows the new choice
        weights_choice.choose(self.session, c)
        self.draw_pr()

    def scores(self) -> np.ndarray:
        """n_info of the chosen network (NaN where it has not scored a frame)."""
        s = self.session
        if s is None:
            return np.zeros(0)
        if self.network is None:
            return np.full(len(s), np.nan)
        return s.scores(self.network.id)

    def reset(self) -> None:
        n = len(self.session) if self.session is not None else 0
        self.policy = make_policy(self.policy_box.currentText(), t_info=self.t_info.value(), persist=self.persist.value(),
                                  t_motion_s=self.t_motion.value(),
                                  n_thresh=self.n_thresh.value(), every=max(n // max(self.n_thresh.value(), 1), 1),
                                  views=SessionViews(self.session) if self.session is not None else None)
        self.current = None
        self._end_of_stream = False
        self._annotated = set(self.session.annotated_frames()) if self.session is not None else set()
        self.candidates.clear()
        self.progress.setRange(0, self.n_thresh.value())
        self.progress.setValue(0)
        self.stop_label.setText("")
        self.current_label.setText("no proposal")

    def _on_frame(self, idx: int) -> None:
        """As frames arrive (playback or live), offer them to the policy; unscored ones go to the live scorer."""
        s = self.session
        if self.policy is None or self.policy.stopped or s is None:
            return
        v = s.score_of(self.network.id, idx) if self.network is not None else None   # one row: runs per shown ping
        if v is None or not np.isfinite(v):
            if self.live_box.isChecked() and s.live_pipeline is not None:
                self._live()                        # a live dive: the pipeline offers every recorded ping
            elif self.live_box.isChecked():
                self._live().offer(idx, idx)
            return
        self._offer(idx, float(v))

    def _live(self):
        if self.live is None:
            # a child process: the network's Python and torch share neither the window's GIL nor its core
            from sonardesk.core.informative.live import start_live_scorer
            self.live, self.live_weights = start_live_scorer(self.session, self.network,
                                                             lambda i, v, lat: self._scored.emit(i, v))
            if self.session.live_pipeline is not None:
                from sonardesk.core.live.pipeline import IndexFeed
                self.session.live_pipeline.attach("informative", IndexFeed(self.live))
            self._status_timer.start()
            self._show_live_status()
        return self.live

    def _show_live_status(self) -> None:
        """Starting, failed, or how many frames it scored and dropped: on a busy machine the scorer can take
        a while to load its network, and drops frames while it is behind; the operator sees which."""
        L = self.live
        if L is None:
            self.live_status.setText("")
            return
        st = L.state
        if st == "starting":
            n = L.dropped + L.waiting
            txt = f"Live scoring: starting (loading the network); {n} frame{'s' * (n != 1)} waited"
        elif st == "failed":
            txt = f"Live scoring failed: {L.failed}"
        elif L.starved:
            from sonardesk.core.live.priority import starved_message
            txt = starved_message("scoring", L.waited_s, L.dropped, L.priority)
        else:
            txt = (f"Live scoring: {L.done} frame{'s' * (L.done != 1)} scored, {L.dropped} dropped "
                   "(offered while it was busy or starting)")
            txt += "" if st == "running" else " (stopped)"
        self.live_status.setText(txt)

    def _on_live_score(self, idx: int, value: float) -> None:
        s = self.session
        if s is None or idx >= len(s):
            return
        if self.live is None:
            return                          # the scorer was closed (network changed) while this was in flight
        self._pending_scores.append((idx, value))
        if not self._score_flush.isActive():
            self._score_flush.start()
        if self.policy is not None and not self.policy.stopped:
            self._offer(idx, value)

    def flush_scores(self, wait: bool = False) -> None:
        """Store the live scores that arrived since the last flush (under the weights that made them), on
        the score writer's thread; wait=True returns once everything handed to it is stored."""
        pending, self._pending_scores = self._pending_scores, []
        self._score_flush.stop()
        if pending and self.session is not None and self.live_weights is not None:
            s, weights = self.session, self.live_weights
            idx, val = (np.array(v) for v in zip(*pending))

            def write():
                s.set_scores(weights, idx, val, notify=False)
                self._scores_stored.emit(s, weights.key)
            self._score_write = self._score_writer.submit(write)
        if wait and self._score_write is not None:
            self._score_write.result(timeout=30)       # an error in the write is raised here
            self._score_write = None
            QtCore.QCoreApplication.sendPostedEvents(self)     # scores_changed before the caller goes on

    def _on_scores_stored(self, session, key: str) -> None:
        if session is self.session:
            session.events.scores_changed.emit(key)

    def close_live(self) -> None:
        self.flush_scores(wait=True)
        if self.live is not None:
            if self.session is not None and self.session.live_pipeline is not None:
                self.session.live_pipeline.release("informative")
            self.live.stop()
            self.live = None
        self._status_timer.stop()
        self.live_status.setText("")

    def _offer(self, idx: int, score: float) -> None:
        s = self.session
        if idx in self._annotated:          # never propose a frame the operator has already annotated
            return
        if idx == len(s) - 1:
            self._end_of_stream = True
        before = len(self.policy.candidates)
        self.policy.offer(idx, int(s.frames.timestamps[idx]), score)
        if len(self.policy.candidates) != before or (self.policy.candidates and self.policy.candidates[-1].frame == idx):
            self._refresh_candidates()
        self._show_state()

    def _show_state(self) -> None:
        """Running, candidates waiting, stopped and why, the end of the stream."""
        p = self.policy
        if p is None:
            self.stop_label.setText("queue not started")
        elif p.stopped:
            self.stop_label.setText(f"stopped: {p.stopped} ({p.annotated} annotated)")
        elif self._end_of_stream:
            self.stop_label.setText(f"end of the dive reached: {p.annotated} of {self.n_thresh.value()} annotated, "
                                    f"{len(p.candidates)} candidate(s) still waiting")
        else:
            self.stop_label.setText(f"running: {len(p.candidates)} candidate(s) waiting, {p.annotated} of "
                                    f"{self.n_thresh.value()} annotated" + (" — press Ready" if p.candidates else ""))

    def _refresh_candidates(self) -> None:
        s = self.session
        self.candidates.clear()
        t0 = s.frames.timestamps[0] if len(s) else 0
        for c in self.policy.candidates[-30:]:
            it = QtWidgets.QListWidgetItem(f"{frame_label(c.frame)}  t {(c.t_ns - t0) * 1e-9:.1f} s  n_info {c.score:.3f}")
            it.setIcon(QtGui.QIcon(thumbnail(s.frames[c.frame].intensity)))
            self.candidates.addItem(it)

    def ready(self) -> None:
        """The operator is ready: propose the best candidate and hand it to the annotator."""
        if self.policy is None or self.current is not None:
            return
        c = self.policy.propose()
        self._refresh_candidates()          # the rest stay candidates
        if c is None:
            self.current_label.setText("no candidate yet" if not self.policy.stopped else "stopped")
            self._show_state()
            return
        self.current = c
        self.current_label.setText(f"annotate {frame_label(c.frame)} (n_info {c.score:.3f}): click 3-6 features, Enter")
        self.session.commands.push(ProposeFrame(c.frame, c.t_ns, c.score, self.policy.name))
        if self.annotator is not None:
            self.annotator.start(c.frame)

    def _done(self, accepted: bool) -> None:
        if self.current is None:
            return
        self.session.commands.push(ResolveProposal(self.current.frame, "annotated" if accepted else "skipped"))
        self.policy.result(accepted)
        if accepted:
            self._annotated.add(self.current.frame)
        self.current = None
        self.progress.setValue(self.policy.annotated)
        self.current_label.setText("no proposal")
        self._show_state()

    def draw_pr(self) -> None:
        s = self.session
        if s is None:
            self.pr.clear()
            return
        t0 = time.perf_counter()
        self._draw_pr(s)
        # it reads every score of the dive: never more than about 5 % of the GUI thread however long it grows
        self._pr_timer.setInterval(max(500, int(20 * (time.perf_counter() - t0) * 1e3)))

    def _draw_pr(self, s: Session) -> None:
        from sklearn.metrics import precision_recall_curve
        self.pr.clear()
        gt = GroundTruth(s)
        labels = s.frame_labels()
        if not gt and not labels:                 # nothing to draw a curve against (a live dive, at first)
            return
        sc = self.scores()
        y = gt.informative() if gt else np.full(len(s), -1)
        n = min(len(sc), len(y))                  # a live recording may add a ping between the two reads
        sc, y = sc[:n], np.asarray(y[:n]).copy()
        for f, v in labels.items():
            if f < n:
                y[f] = int(v)
        ok = (y >= 0) & np.isfinite(sc)
        if ok.sum() < 2 or len(set(y[ok])) < 2:
            return
        p, r, th = precision_recall_curve(y[ok], sc[ok])
        self.pr.plot(r, p, pen=pg.mkPen("#4aa3ff", width=2))
        k = int(np.argmin(np.abs(th - self.t_info.value()))) if th.size else 0
        self.pr.plot([r[k]], [p[k]], pen=None, symbol="o", symbolBrush="#ffb000")
