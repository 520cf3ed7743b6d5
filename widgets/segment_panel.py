"""The segment annotation panel: classes, the current frame's segments, keyboard labelling, propagation,
suggestions, parameters with instant preview, and training in a worker with its results."""

from __future__ import annotations

import time
from PySide6 import QtCore, QtWidgets

from sonardesk.core.segments.naming import dump, enhanced, name_segments
from sonardesk.core.segments.params import SegmentationParams
from sonardesk.core.segments.pipeline import (StoredSegment, ensure_frame_segments, frame_segments, latest_model,
                                              params_for_session, pattern_for, segment_frame, set_params, store_segments)
from sonardesk.core.segments.propagation import nearest_labelled_frame, propagate
from sonardesk.core.segments.semantic_map import LiveSemanticMap
from sonardesk.core.session import Compound, LabelSegments, LabelSource, Session
from sonardesk.core.session.operator_commands import AddClass
from sonardesk.core.session.palette import next_class_color

from .background import BackgroundCall
from .labels import frame_label
from .class_editor import ClassEditor
from .insonification_job import PatternJob
from .peak_params import PeakParamsBox
from .segment_live_overlay import LiveOverlayMixin
from .segment_hit import segment_at
from .segment_overlay import SegmentOverlay
from .segmenter_box import SegmenterBox


# the live overlay follows at most 30 frames a second: at 1x every ping of a 20 Hz sonar (with room for
# timer jitter), when playing faster or scrubbing a subset, so it never takes more than live work needs
LIVE_MIN_INTERVAL_S = 1 / 30


class SegmentPanel(LiveOverlayMixin, QtWidgets.QWidget):
    train_requested = QtCore.Signal()       # the app runs training in a worker
    _live_ready = QtCore.Signal(object)     # LiveSegments from the live worker's thread, handled on the GUI thread

    def __init__(self, session: Session | None = None, sonar_view=None, parent=None, connect_clicks: bool = True):
        super().__init__(parent)
        self.session: Session | None = None
        self.view = sonar_view
        self.segments: list[StoredSegment] = []
        self.selected: int | None = None
        self._storing = False          # the panel's own store calls: _load_frame shows their result itself
        self.model = None
        self.suggestions: dict[int, tuple[str, float]] = {}
        self.overlay = SegmentOverlay()
        if sonar_view is not None:
            sonar_view.add_overlay(self.overlay)
            if connect_clicks:                 # the window routes clicks itself (feature annotation first)
                sonar_view.clicked.connect(self.click_at)

        self.class_list = ClassEditor(self)
        self.class_list.setMaximumHeight(150)
        add = QtWidgets.QPushButton("Add class…")
        add.clicked.connect(self._add_class)
        self.model_loader = BackgroundCall(self)
        self.pattern_job = PatternJob(self)
        self.pattern_job.ready.connect(self._pattern_ready)
        self.filter_box = QtWidgets.QComboBox()
        self.filter_box.currentIndexChanged.connect(lambda _: self._refresh_table())
        self.table = QtWidgets.QTableWidget(0, 5)
        self.table.setHorizontalHeaderLabels(["id", "class", "source", "conf.", "px"])
        self.table.setSelectionBehavior(QtWidgets.QAbstractItemView.SelectRows)
        self.table.setMinimumHeight(230)         # eight rows at least: the table is what a labeller reads
        self.table.setEditTriggers(QtWidgets.QAbstractItemView.NoEditTriggers)
        self.table.itemSelectionChanged.connect(self._table_selected)
        self.progress_label = QtWidgets.QLabel("")
        self.auto_propagate = QtWidgets.QCheckBox("Propagate labels to the next frames")
        self.auto_propagate.setChecked(True)
        self.suggest_box = QtWidgets.QCheckBox("Suggest labels with the current model")
        self.suggest_box.toggled.connect(lambda _: self._load_frame())
        self.live_box = QtWidgets.QCheckBox("Live")
        self.live_box.setToolTip("While the dive plays, each frame is segmented and its segments named by the "
                                 "current model off the GUI thread; stop on a frame to label it.")
        self.live_box.setChecked(True)
        self.live_box.toggled.connect(lambda on: None if on else self.close_live())
        self.live_label = QtWidgets.QLabel("segment and classify every frame shown")
        self.live_label.setMinimumWidth(10)
        self.live_conf = QtWidgets.QDoubleSpinBox(minimum=0.0, maximum=1.0, singleStep=0.05, decimals=2, value=0.5)
        self.live_conf.setPrefix("name ≥ ")
        self.live_conf.setToolTip("Live: segments whose predicted class is less certain than this are drawn "
                                  "grey, without a name")
        self.live_conf.valueChanged.connect(self._live_conf_changed)
        self.live = None                  # LiveProcess running the live classifier, made on the first frame
        self.live_result = None
        self._live_offered_at = 0.0
        self.live_map = LiveSemanticMap()
        self._live_map_published = 0.0
        self._live_ready.connect(self._on_live)
        accept = QtWidgets.QPushButton("Accept (Enter)")
        accept.clicked.connect(self.accept_pending)
        clear = QtWidgets.QPushButton("Clear label")
        clear.clicked.connect(lambda: self.assign(None))
        self.train_btn = QtWidgets.QPushButton("Train classifier…")
        self.train_btn.clicked.connect(self.train_requested.emit)
        self.model_kind = QtWidgets.QComboBox(objectName="segmentModelKind", toolTip="what the trained classifier is")
        self.model_kind.addItem("SVM on features (paper)", "svm")
        self.model_kind.addItem("CNN on segment patches", "cnn")
        self.params_box = PeakParamsBox()           # the peak rule's, with instant preview
        self.params_box.changed.connect(self._preview)
        self.params_box.apply_requested.connect(self.apply_params)

        lay = QtWidgets.QVBoxLayout(self)
        # the panel grows at once when a line appears (the namer's warning, a live line): without this the
        # scroll area round it gave the new height a turn of the event loop later, and a layout in between
        # squeezed the rows under the table's minimum height onto it (a CI run: the progress line 27 px over it)
        lay.setSizeConstraint(QtWidgets.QLayout.SetMinimumSize)
        lay.addWidget(QtWidgets.QLabel("Classes (number keys assign, double-click renames)"))
        lay.addWidget(self.class_list)
        lay.addWidget(add)
        row = QtWidgets.QHBoxLayout()
        row.addWidget(QtWidgets.QLabel("Show"))
        row.addWidget(self.filter_box, 1)
        lay.addLayout(row)
        lay.addWidget(self.table, 1)
        lay.addWidget(self.progress_label)
        lay.addWidget(self.auto_propagate)
        lay.addWidget(self.suggest_box)
        live_row = QtWidgets.QHBoxLayout()
        live_row.addWidget(self.live_box)
        live_row.addWidget(self.live_conf)
        live_row.addWidget(self.live_label, 1)
        lay.addLayout(live_row)
        row2 = QtWidgets.QHBoxLayout()
        for w in (accept, clear, self.model_kind, self.train_btn):
            row2.addWidget(w)
        lay.addLayout(row2)
        self.segmenter_box = SegmenterBox(self)
        self.segmenter_box.changed.connect(self.apply_params)
        lay.addWidget(self.segmenter_box)
        lay.addWidget(self.params_box)
        self._last_frame: int | None = None
        self._frame_timer = QtCore.QTimer(self, singleShot=True, interval=120, timeout=self._load_frame)
        self.set_session(session)

    # --- session ---------------------------------------------------------------------------------
    def set_session(self, session: Session | None) -> None:
        self.close_live()
        self.live_map = LiveSemanticMap()
        if self.session is not None:
            ev = self.session.events
            ev.current_frame.disconnect(self._on_frame)
            ev.segment_labels_changed.disconnect(self._labels_changed)
            ev.segments_changed.disconnect(self._segments_changed)
            ev.classes_changed.disconnect(self._refresh_classes)
            ev.models_changed.disconnect(self._model_changed)
        self.session = session
        self.class_list.set_session(session)
        self.segmenter_box.set_session(session)
        self.pattern_job.cancel()
        self.model_loader.cancel()
        self.segments, self.selected, self.model, self._last_frame = [], None, None, None
        if session is None:
            self.overlay.set_segments([], {}, {}, None)
            return
        ev = session.events
        ev.current_frame.connect(self._on_frame)
        ev.segment_labels_changed.connect(self._labels_changed)
        ev.segments_changed.connect(self._segments_changed)
        ev.classes_changed.connect(self._refresh_classes)
        ev.models_changed.connect(self._model_changed)
        self._show_params(params_for_session(session))
        self._refresh_classes()
        self._model_changed()
        if self.isVisible():
            self._load_frame()

    def showEvent(self, ev) -> None:
        super().showEvent(ev)
        self._load_frame()

    def _model_changed(self) -> None:
        """A stored classifier is re-fitted from its training data: on a thread, never the GUI's."""
        s = self.session
        if s is None:
            self.model = None
            return
        path = str(s.path)

        def fit():
            with Session.open(path, check=False) as own:
                return latest_model(own)
        self.model_loader.call(fit, self._model_ready)

    def _model_ready(self, model) -> None:
        if isinstance(model, Exception):
            self.live_label.setText(f"stored classifier unusable: {model}")
            model = None
        self.model = model
        if self.live is not None:
            self.live.control("model", dump(self.model) if self.model is not None else None)
        if self.suggest_box.isChecked() and self.isVisible():
            self._load_frame()

    def _pattern_ready(self, gid: int) -> None:
        """The insonification pattern was estimated off the GUI thread: segment the frame now."""
        if self.session is not None and self.isVisible():
            self._load_frame()

    # --- classes -----------------------------------------------------------------------------------
    def _refresh_classes(self) -> None:
        s = self.session
        self.class_list.clear()
        self.filter_box.blockSignals(True)
        cur = self.filter_box.currentText()
        self.filter_box.clear()
        self.filter_box.addItems(["all segments", "unlabelled"])
        if s is None:
            return
        self.class_list.refresh()
        for c in s.classes():
            self.filter_box.addItem(c.name)
        i = self.filter_box.findText(cur)
        self.filter_box.setCurrentIndex(max(i, 0))
        self.filter_box.blockSignals(False)
        self.progress_label.setText(f"{s.label_count()} labelled of {s.segment_count()} segments stored")

    def _add_class(self) -> None:
        name, ok = QtWidgets.QInputDialog.getText(self, "New class", "Class name")
        if ok and name.strip() and self.session is not None:
            self.session.commands.push(AddClass(name.strip(), next_class_color(c.color for c in self.session.classes())))

    # --- frames and segments -------------------------------------------------------------------------
    def _on_frame(self, idx: int) -> None:
        # every shown frame goes to the live classifier (its own thread); the frame is loaded for labelling
        # from the store when it stays (paused, stepping): during playback the debounce keeps the GUI free
        if not self.isVisible() or self.session is None:
            return
        now = time.perf_counter()
        if self.live is not None and self.live.warnings:
            self.live_label.setText(f"live: {self.live.warnings[-1]}")
        if self.live is not None and (self.live.failed or not self.live.alive):
            self.live_label.setText(f"live classifier stopped ({self.live.failed or 'process ended'}); restarting")
            self.close_live()                 # the next frame starts a fresh one
        elif self.live_box.isChecked() and self.session.live_pipeline is not None:
            self._live_classifier()                 # a live dive: the pipeline offers every recorded ping
        elif self.live_box.isChecked() and len(self.session) and now - self._live_offered_at >= LIVE_MIN_INTERVAL_S:
            self._live_offered_at = now
            self._live_classifier().offer(idx, idx)
        if self.live is not None and self.live.state == "starting":      # loading torch and the model: seconds
            n = self.live.dropped + self.live.waiting
            self.live_label.setText(f"live: starting the classifier (loading the model); {n} frame{'s' * (n != 1)} waited")
        elif self.live is not None and self.live.starved:
            from sonardesk.core.live.priority import starved_message
            self.live_label.setText(starved_message("naming", self.live.waited_s, self.live.dropped, self.live.priority))
        self._frame_timer.start()

    def _load_frame(self) -> None:
        s = self.session
        if s is None or not len(s):
            return
        idx = s.current_index
        prev = self._last_frame
        if s.recording and idx >= len(s) - 2:
            return          # the live head: the live overlay names it; stored segments wait for the pilot to stop
        if not frame_segments_ready(s, idx):
            # the first stop on a geometry estimates its insonification pattern from many frames: off the GUI thread
            self.pattern_job.start(s, idx)
            self.progress_label.setText("estimating the insonification pattern of this sonar geometry…")
            return
        self.segments = self._own(ensure_frame_segments, s, idx)
        self._last_frame = idx
        if self.auto_propagate.isChecked() and prev is not None and prev != idx and not s.segment_labels(idx):
            src = nearest_labelled_frame(s, idx, 1 if idx > prev else -1)
            if src is not None:
                found = propagate(s, src, idx)
                if found:          # one undo step for the labels carried into this frame
                    s.commands.push(Compound(f"propagate {len(found)} label(s) to {frame_label(idx)}", [
                        LabelSegments([sid], cid, source=LabelSource.PROPAGATED, confidence=score)
                        for sid, cid, score in found]))
        self.suggestions = {}
        if self.suggest_box.isChecked() and self.model is not None and self.segments:
            img = enhanced(s, idx) if getattr(self.model, "needs_image", False) else None
            pred, conf = name_segments(self.model, img, self.segments, [g.features for g in self.segments])
            self.suggestions = {g.id: (str(p), float(c)) for g, p, c in zip(self.segments, pred, conf)}
        if self.selected not in {g.id for g in self.segments}:
            self.selected = self.segments[0].id if self.segments else None
        self._refresh()
        if self.live_map.frames:
            self.live_map.publish(s)          # what the last pings of the playback added (publishing is throttled)
        if self.live_box.isChecked():
            self._live_classifier()           # ready before playback starts (the pattern is stored by now)
            self.live_label.setText(f"labelling {frame_label(idx)}; plays live")

    def _labels_changed(self, frame: int) -> None:
        if self.session is not None and frame == self.session.current_index:
            self._refresh()
        self._refresh_classes()

    def _segments_changed(self, frame: int) -> None:
        """A segment drawn or deleted: show the stored ones (a worker's events wait for the next frame)."""
        s = self.session
        if (s is not None and not self._storing and frame in (s.current_index, -1)
                and QtCore.QThread.currentThread() is self.thread()):
            self.segments = frame_segments(s, s.current_index)
            self._refresh()

    def _own(self, store, *args):
        """A store call of the panel's own, whose result _load_frame shows: its event is not followed too."""
        self._storing = True
        try:
            return store(*args)
        finally:
            self._storing = False

    def _refresh(self) -> None:
        s = self.session
        labels = s.segment_labels(s.current_index)
        classes = {c.id: c for c in s.classes()}
        by_name = {c.name: c for c in classes.values()}
        colors = {sid: classes[cid].color for sid, (cid, src, _) in labels.items() if cid in classes}
        sugg = {sid: by_name[n].color for sid, (n, _) in self.suggestions.items() if n in by_name and sid not in labels}
        pending = {sid for sid, (_, src, _) in labels.items() if src is LabelSource.PROPAGATED}
        for sid in pending:
            sugg[sid] = colors.pop(sid, "#ffffff")
        self.overlay.set_segments(self.segments, colors, sugg, self.selected)
        self._refresh_table()
        self.progress_label.setText(f"{s.label_count()} labelled of {s.segment_count()} segments stored")

    def _refresh_table(self) -> None:
        s = self.session
        if s is None:
            return
        labels = s.segment_labels(s.current_index)
        names = {c.id: c.name for c in s.classes()}
        drawn = set(s.drawn_segment_ids(s.current_index))
        flt = self.filter_box.currentText()
        rows = []
        for g in self.segments:
            cid, src, conf = labels.get(g.id, (None, None, None))
            src = src.value if src is not None else ""
            name = names.get(cid, "")
            if g.id in self.suggestions and cid is None:
                name, src, conf = self.suggestions[g.id][0], "suggested", self.suggestions[g.id][1]
            if flt == "unlabelled" and cid is not None:
                continue
            if flt not in ("all segments", "unlabelled", "") and name != flt:
                continue
            rows.append((g, name, src, conf))
        self.table.blockSignals(True)
        self.table.setRowCount(len(rows))
        for r, (g, name, src, conf) in enumerate(rows):
            sid = f"{g.id} drawn" if g.id in drawn else g.id      # operator work: Delete and Shift+O act on it
            for c, v in enumerate((sid, name, src, "" if conf is None else f"{conf:.2f}", int(g.mask.sum()))):
                it = QtWidgets.QTableWidgetItem(str(v))
                it.setData(QtCore.Qt.UserRole, g.id)
                self.table.setItem(r, c, it)
            if g.id == self.selected:
                self.table.selectRow(r)
        self.table.blockSignals(False)

    def _table_selected(self) -> None:
        items = self.table.selectedItems()
        if items:
            self.select(items[0].data(QtCore.Qt.UserRole))

    # --- operator actions -------------------------------------------------------------------------
    def select(self, sid: int | None) -> None:
        self.selected = sid
        self._refresh()

    def select_next(self, step: int = 1) -> None:
        if not self.segments:
            return
        ids = [g.id for g in self.segments]
        i = ids.index(self.selected) if self.selected in ids else -1
        self.select(ids[(i + step) % len(ids)])

    def click_at(self, r: float, theta: float, modifiers=None) -> None:
        if self.session is not None:
            sid = segment_at(self.view, self.segments, r, theta)
            if sid is not None:
                self.select(sid)

    def assign_number(self, k: int) -> None:
        """Number key k (1-based) gives the selected segment the k-th class."""
        s = self.session
        if s is None:
            return
        classes = s.classes()
        if 1 <= k <= len(classes):
            self.assign(classes[k - 1].id)

    def assign(self, class_id: int | None) -> None:
        if self.session is None or self.selected is None:
            return
        self.session.commands.push(LabelSegments([self.selected], class_id))
        self.select_next()

    def accept_pending(self) -> None:
        """Enter: the propagated labels and the model's suggestions on this frame become the operator's."""
        s = self.session
        if s is None:
            return
        labels = s.segment_labels(s.current_index)
        by_name = {c.name: c.id for c in s.classes()}
        cmds = [LabelSegments([sid], cid, source=LabelSource.PROPAGATION_CONFIRMED, confidence=conf)
                for sid, (cid, src, conf) in labels.items() if src is LabelSource.PROPAGATED]
        cmds += [LabelSegments([sid], by_name[name], source=LabelSource.SUGGESTION_ACCEPTED, confidence=conf)
                 for sid, (name, conf) in self.suggestions.items() if sid not in labels and name in by_name]
        if cmds:               # one operator action, one undo step
            s.commands.push(Compound(f"accept {len(cmds)} label(s) on {frame_label(s.current_index)}", cmds))

    # --- parameters -------------------------------------------------------------------------------
    def _show_params(self, p: SegmentationParams) -> None:
        self.params_box.show_params(p)

    def current_params(self) -> SegmentationParams:
        return self.params_box.params(params_for_session(self.session))

    def _preview(self, *_) -> None:
        s = self.session
        if s is None or not len(s):
            return
        idx = s.current_index
        segs, feats = segment_frame(s, idx, self.current_params(), pattern_for(s, idx, estimate=False))
        preview = [StoredSegment(-(i + 1), idx, g.bbox, g.mask_patch(), d) for i, (g, d) in enumerate(zip(segs, feats))]
        self.overlay.set_segments(preview, {}, {}, None)
        self.progress_label.setText(f"preview: {len(segs)} segments with these parameters")

    def apply_params(self) -> None:
        s = self.session
        set_params(s, self.current_params())    # the peak rule's; the session's segmenter (segmenter_box) segments
        self.close_live()                       # the next shown frame starts one with these parameters
        idx = s.current_index
        segs, feats = segment_frame(s, idx, None, pattern_for(s, idx))
        self._own(store_segments, s, idx, segs, feats)
        self._load_frame()


def frame_segments_ready(s: Session, idx: int) -> bool:
    """Stored segments, or a pattern to make them with (or too few frames to estimate one)."""
    return s.is_segmented(idx) or len(s) < 10 or pattern_for(s, idx, estimate=False) is not None
