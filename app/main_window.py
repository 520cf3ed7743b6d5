"""The main window: composes the views and panels around the one Session; menus, shortcuts, settings."""

from __future__ import annotations

import gc
import os

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

from sonardesk.core.errors import user_message
from sonardesk.core.session import Session
from sonardesk.widgets.help_overlay import HelpOverlay
from sonardesk.widgets.info_panels import FrameInfoPanel, SessionInfoPanel
from sonardesk.widgets.overlays import GroundTruthOverlay
from sonardesk.widgets.sonar_view import SonarView
from sonardesk.widgets.timeline import Timeline

from . import settings as st
from .dialogs import SimulateDialog
from .window_actions import FileActions, InformativeActions
from .workers import run_with_progress


class MainWindow(FileActions, InformativeActions, QtWidgets.QMainWindow):
    session_changed = QtCore.Signal(object)
    number_key = QtCore.Signal(int)          # 1..9 for the labelling panels

    def __init__(self, qsettings: QtCore.QSettings | None = None, with_3d: bool = True):
        super().__init__()
        self.setWindowTitle("SonarDesk")
        self.setObjectName("SonarDeskMainWindow")
        self.settings = qsettings or st.settings()
        self.session: Session | None = None
        self.workers = []
        self.sonar_view = SonarView()
        self.setCentralWidget(self.sonar_view)
        self.gt_overlay = self.sonar_view.add_overlay(GroundTruthOverlay())
        self.timeline = Timeline()
        self.docks: dict[str, QtWidgets.QDockWidget] = {}
        self.panels: dict[str, QtWidgets.QWidget] = {}
        self._add_dock("Timeline", self.timeline, QtCore.Qt.BottomDockWidgetArea)
        self.add_panel("Session", SessionInfoPanel())
        self.add_panel("Frame", FrameInfoPanel())
        from sonardesk.widgets.segment_panel import SegmentPanel
        self.segment_panel = SegmentPanel(sonar_view=self.sonar_view, connect_clicks=False)
        self.add_panel("Segments", self.segment_panel)
        self.number_key.connect(self.segment_panel.assign_number)
        from .segment_training import run_segmenter_training, run_training
        self.segment_panel.train_requested.connect(lambda: run_training(self, self.segment_panel.model_kind.currentData()))
        self.segment_panel.segmenter_box.train_requested.connect(lambda source: run_segmenter_training(self, source=source))
        self.segment_panel.segmenter_box.retrain_namer.connect(lambda: run_training(self, "cnn"))
        from sonardesk.widgets.feature_annotator import FeatureAnnotator
        from sonardesk.widgets.proposal_panel import ProposalPanel
        self.annotator = FeatureAnnotator()
        self.sonar_view.add_overlay(self.annotator)
        self.annotator.status.connect(lambda m: self.statusBar().showMessage(m, 8000))
        self.sonar_view.clicked.connect(self._route_click)
        self.sonar_view.right_clicked.connect(self._view_menu_at)
        self.proposal_panel = ProposalPanel(annotator=self.annotator)
        self.add_panel("Proposals", self.proposal_panel)
        self.proposal_panel.score_requested.connect(self.score_session)
        self.proposal_panel.train_requested.connect(self.train_network)
        from sonardesk.widgets.semantic_map import SemanticMapView
        self.add_panel("Map", SemanticMapView())
        from sonardesk.widgets.recon_panel import ReconstructionPanel
        self.recon_panel = ReconstructionPanel()
        self.add_panel("Reconstruction", self.recon_panel)
        from .reconstruction import ReconstructionFollower
        self.recon = ReconstructionFollower(self)
        self.session_changed.connect(self.recon.set_session)
        self.recon.message.connect(self.proposal_panel.recon_label.setText)
        self.recon_panel.run_requested.connect(self.recon.run)
        self.recon.message.connect(self.recon_panel.info.setText)
        self.recon.message.connect(lambda m: self.statusBar().showMessage(m, 10000))
        from .mapping import install as install_mapping
        self.mapping = install_mapping(self)
        from .live import install as install_live
        install_live(self)
        from .segment_drawing import install as install_drawing
        install_drawing(self)
        self.docks["Frame"].raise_()          # the light panel in front; the heavy ones work when shown
        self.scene3d = None
        if with_3d:
            from sonardesk.widgets.scene_3d import Scene3D
            self.scene3d = Scene3D()
            self.recon_panel.selected.connect(self.scene3d.draw_reconstruction)
            self.mapping_panel.run_selected.connect(self.scene3d.draw_field_map)
            self.mapping_panel.before_toggled.connect(self.scene3d.show_before_registration)
            self._add_dock("3D", self.scene3d, QtCore.Qt.RightDockWidgetArea)
        self.help = HelpOverlay(self)
        self._build_menus()
        self._build_shortcuts()
        self.statusBar().showMessage("Ready")
        from . import key_guard
        key_guard.install(QtWidgets.QApplication.instance())
        scr = self.screen().availableGeometry() if self.screen() is not None else QtCore.QRect(0, 0, 1920, 1080)
        self.resize(int(scr.width() * 0.92), int(scr.height() * 0.92))     # not a fixed 1500 x 950
        self._default_state = self.saveState()
        self.layout_name: str | None = None
        self.restore_layout()

    # --- composition ---------------------------------------------------------------------
    def _add_dock(self, title: str, widget: QtWidgets.QWidget, area) -> QtWidgets.QDockWidget:
        d = QtWidgets.QDockWidget(title, self)
        d.setObjectName(f"dock-{title}")
        d.setWidget(widget)
        self.addDockWidget(area, d)
        self.docks[title] = d
        return d

    def add_panel(self, title: str, widget: QtWidgets.QWidget) -> QtWidgets.QDockWidget:
        """A side panel, tabbed with the others on the right; it gets set_session() like every view.
        Form-like panels scroll rather than impose their full height on the window (laptop screens)."""
        holder = widget
        if title in ("Session", "Frame", "Proposals", "Segments"):
            if widget.layout() is not None:     # grow at once when a line appears, never squeeze rows together
                widget.layout().setSizeConstraint(QtWidgets.QLayout.SetMinimumSize)
            holder = QtWidgets.QScrollArea()
            holder.setWidgetResizable(True)
            holder.setFrameShape(QtWidgets.QFrame.NoFrame)
            holder.setWidget(widget)
        d = self._add_dock(title, holder, QtCore.Qt.RightDockWidgetArea)
        first = next((x for name, x in self.docks.items() if name in self.panels and x is not d), None)
        if first is not None:
            self.tabifyDockWidget(first, d)
        self.panels[title] = widget
        if self.session is not None and hasattr(widget, "set_session"):
            widget.set_session(self.session)
        if hasattr(self, "view_menu"):
            self.view_menu.insertAction(self._view_sep, d.toggleViewAction())
        return d

    def views(self) -> list:
        v = [self.sonar_view, self.timeline, *self.panels.values()]
        if self.scene3d is not None:
            v.append(self.scene3d)
        return v

    # --- session ---------------------------------------------------------------------
    def set_session(self, session: Session | None) -> None:
        old = self.session
        self.session = session
        for w in self.views():
            w.set_session(session)
        if old is not None and old is not session:
            old.close()
        if session is not None:
            session.commands.changed.connect(self._update_undo)
            self.setWindowTitle(f"SonarDesk — {session.name} ({session.path.name})")
            self._remember(str(session.path))
            self.statusBar().showMessage(f"Opened {session.path} — {len(session)} frames" + (
                "; ranges are assumed (1 cm per pixel): set the true range in the Frame panel"
                if session.range_assumed else ""))
        else:
            self.setWindowTitle("SonarDesk")
        if old is not None and old is not session:
            try:
                old.commands.changed.disconnect(self._update_undo)
            except (TypeError, ValueError, RuntimeError):
                pass
        self._update_undo()
        self.session_changed.emit(session)
        if session is not None:
            settle_heap()

    def open_path(self, path: str, background: bool = True) -> None:
        """Open a session file; errors show as a dialog naming the file and the problem."""
        if not background:
            try:
                self.set_session(Session.open(path))
            except Exception as e:
                self.show_error(e)
            return
        self.run_job(f"Opening {os.path.basename(path)}…", lambda progress: Session.open(path), self.set_session)

    def run_job(self, title: str, fn, on_done=None, on_cancel=None):
        w = run_with_progress(self, title, fn, on_done, self.show_error,
                              on_cancel or (lambda msg: self.statusBar().showMessage(msg)), self.show_bug,
                              on_finished=self._forget_finished_workers)
        if not w.isFinished():
            self.workers.append(w)
        return w

    def _forget_finished_workers(self) -> None:
        """A worker's end, delivered on the GUI thread: the list holds only jobs still running."""
        self.workers = [w for w in self.workers if not w.isFinished()]

    def show_error(self, e, details: str | None = None) -> None:
        """An expected problem: one line (the file and what is wrong). A bug: its one line, with the
        traceback behind Details and the log file's path."""
        if not isinstance(e, str) and user_message(e) is None and details is None:
            import traceback
            details = "".join(traceback.format_exception(e))
        msg = e if isinstance(e, str) else (user_message(e) or f"{type(e).__name__}: {e}")
        self.statusBar().showMessage(msg.splitlines()[0] if msg else "error")
        box = QtWidgets.QMessageBox(QtWidgets.QMessageBox.Critical, "SonarDesk", msg.splitlines()[0] if msg else "error",
                                    QtWidgets.QMessageBox.Ok, self)
        box.setObjectName("errorDialog")
        if details:
            from .logs import log_bug
            path = log_bug(msg, details)
            box.setInformativeText(f"This is a bug in SonarDesk. The details are in {path}.")
            box.setDetailedText(details)
        elif getattr(e, "details", ""):                    # e.g. SQLite's integrity report: behind Details
            from .logs import setup_logging
            import logging
            logging.getLogger("sonardesk").warning("%s\n%s", msg, e.details)
            box.setInformativeText(f"The full report is under Details and in {setup_logging()}.")
            box.setDetailedText(e.details)
        if getattr(e, "damaged", False):
            b = box.addButton("Salvage…", QtWidgets.QMessageBox.ActionRole)
            b.clicked.connect(lambda: self.salvage(e.path))
        box.open()
        self._last_error = box

    def show_bug(self, msg: str, details: str) -> None:
        self.show_error(msg, details)

    # --- menus -------------------------------------------------------------------------
    def _build_menus(self) -> None:
        mb = self.menuBar()
        fm = mb.addMenu("&File")
        self.act_new = fm.addAction("&New simulated session…", self.new_simulated, QtGui.QKeySequence.New)
        self.act_open = fm.addAction("&Open…", self.open_dialog, QtGui.QKeySequence.Open)
        self.recent_menu = fm.addMenu("Open &recent")
        self.act_save_copy = fm.addAction("Save a &copy…", self.save_copy_dialog, QtGui.QKeySequence("Ctrl+Shift+S"))
        fm.addSeparator()
        self.act_import = fm.addAction("&Import log…", self.import_dialog, QtGui.QKeySequence("Ctrl+I"))
        self.act_export = fm.addAction("&Export to ROS 2 bag…", self.export_dialog, QtGui.QKeySequence("Ctrl+E"))
        from . import training_set_actions as tsa
        self.act_export_training = fm.addAction("Export &training set (COCO, CSV)…", lambda: tsa.export_training_set(self))
        self.act_import_labels = fm.addAction("Import &labels (COCO, CSV)…", lambda: tsa.import_labels(self))
        fm.addSeparator()
        fm.addAction("Session &info", lambda: self.docks["Session"].raise_())
        fm.addAction("&Campaign…", self.campaign_dialog)
        fm.addSeparator()
        from .live import build_menu
        build_menu(self, fm, fm.addAction("&Quit", self.close, QtGui.QKeySequence.Quit))
        em = mb.addMenu("&Edit")
        self.act_undo = em.addAction("&Undo", self.undo, QtGui.QKeySequence("Ctrl+Z"))
        self.act_redo = em.addAction("&Redo", self.redo, QtGui.QKeySequence("Ctrl+Shift+Z"))
        em.addSeparator()
        from .segment_drawing import menu_action
        self.act_draw_segment = menu_action(self, em)
        from .segment_brush import install as install_brush
        install_brush(self, em)
        rm = mb.addMenu("&Reconstruction")
        rm.addAction("Reconstruct the &annotated frames", lambda: self.recon.run("annotated"), QtGui.QKeySequence("Ctrl+R"))
        rm.addAction("Reconstruct the accepted &proposals", lambda: self.recon.run("proposed"))
        self.view_menu = vm = mb.addMenu("&View")
        for d in self.docks.values():
            vm.addAction(d.toggleViewAction())
        self._view_sep = vm.addSeparator()
        self.act_polar = vm.addAction("&Polar view", lambda: self.sonar_view.set_polar_mode(not self.sonar_view.polar_mode),
                                      QtGui.QKeySequence("P"))
        self.act_log = vm.addAction("&Log intensity", lambda: self.sonar_view.log_box.toggle(), QtGui.QKeySequence("L"))
        vm.addAction("&Ground truth overlay", lambda: self.gt_overlay.set_visible(not self.gt_overlay.visible))
        lm = vm.addMenu("&Layout")
        from .layouts import LAYOUTS, TITLES
        self.layout_actions = {}
        group = QtGui.QActionGroup(self)
        for k, name in enumerate(LAYOUTS, start=1):
            a = lm.addAction(TITLES[name], lambda n=name: self.set_layout(n), QtGui.QKeySequence(f"Ctrl+{k}"))
            a.setCheckable(True)
            group.addAction(a)
            self.layout_actions[name] = a
        lm.addSeparator()
        vm.addAction("&Reset layout", self.reset_layout)
        hm = mb.addMenu("&Help")
        hm.addAction("&Keyboard shortcuts", self.help.toggle, QtGui.QKeySequence("F1"))
        hm.addAction("&About SonarDesk", self.about)
        self._refresh_recent()

    def _build_shortcuts(self) -> None:
        from .shortcuts import install
        install(self)

    def _route_click(self, r: float, theta: float, modifiers=None) -> None:
        """A click on the view is a feature while a frame is being annotated, else it selects a segment
        (never both: a feature click must not also select the segment under it)."""
        if self.annotator.active_frame is None and self.brush.active:
            self.brush.click(r, theta, modifiers)
        elif self.annotator.active_frame is None and self.drawing.active:
            self.drawing.click(r, theta)
        elif self.annotator.active_frame is None and self.measure.active:
            self.measure.add_point(r, theta)
        elif self.annotator.active_frame is None:
            self.segment_panel.click_at(r, theta, modifiers)

    def _view_menu_at(self, r: float, theta: float) -> None:
        """Right-click on the view (when not deleting a feature): SonarDesk's own short menu."""
        if self.annotator.active_frame is not None:
            return
        v = self.sonar_view
        m = QtWidgets.QMenu(self)
        m.addAction("Auto levels", v.auto_levels)
        m.addAction("Fan view" if v.polar_mode else "Polar view (range × beam)", lambda: v.set_polar_mode(not v.polar_mode))
        m.addAction("Fit the whole fan", lambda: v.plot.autoRange(padding=0.02))
        m.addAction(f"Copy position (r {r:.2f} m, θ {np.degrees(theta):+.1f}°)",
                    lambda: QtWidgets.QApplication.clipboard().setText(v.describe(r, theta)))
        self._view_menu = m
        m.popup(QtGui.QCursor.pos())

    def enter_pressed(self) -> None:
        """Enter accepts the features being clicked (the annotator says why not), otherwise the pending labels."""
        if self.annotator.active_frame is not None:
            self.annotator.accept()
        elif self.drawing.active:
            self.drawing.finish()
        else:
            self.segment_panel.accept_pending()

    def escape_pressed(self) -> None:
        if self.help.isVisible():
            self.help.hide()
        elif self.brush.active:
            self.brush.end("brushing ended")
        elif self.drawing.active:
            self.drawing.toggle()
        elif self.annotator.active_frame is not None:
            self.annotator.skip()

    def _update_undo(self) -> None:
        c = self.session.commands if self.session is not None else None
        self.act_undo.setEnabled(bool(c and c.can_undo))
        self.act_redo.setEnabled(bool(c and c.can_redo))
        self.act_undo.setText(f"&Undo {c.undo_text}" if c and c.can_undo else "&Undo")
        self.act_redo.setText(f"&Redo {c.redo_text}" if c and c.can_redo else "&Redo")

    def undo(self) -> None:
        if self.session is not None:
            self._guard(self.session.commands.undo)

    def redo(self) -> None:
        if self.session is not None:
            self._guard(self.session.commands.redo)

    def _guard(self, fn, *a):
        try:
            return fn(*a)
        except Exception as e:          # noqa: BLE001  (a bug gets the dialog with its traceback)
            self.show_error(e)

    # --- file actions ------------------------------------------------------------------
    def open_dialog(self) -> None:
        p, _ = QtWidgets.QFileDialog.getOpenFileName(self, "Open session", "", "SonarDesk session (*.sonardesk);;All files (*)")
        if p:
            self.open_path(p)

    def new_simulated(self) -> None:
        dlg = SimulateDialog(self)
        if dlg.exec() != QtWidgets.QDialog.Accepted:
            return
        v = dlg.values()
        if not v["out"]:
            return self.show_error("choose where to save the new session")
        from sonardesk.core.sim import simulate
        self.run_job(f"Simulating {v['name']}…", lambda progress: simulate(
            v["name"], v["out"], seed=v["seed"], frames=v["frames"], beams=v["beams"], bins=v["bins"], progress=progress),
            self.set_session)

    def import_dialog(self) -> None:
        try:
            from .import_dialog import ImportDialog
        except ModuleNotFoundError:
            return self.show_error("importing logs is not available in this build")
        ImportDialog(self).run()

    def export_dialog(self) -> None:
        if self.session is None:
            return self.show_error("open a session to export")
        try:
            from .import_dialog import export_session_dialog
        except ModuleNotFoundError:
            return self.show_error("exporting is not available in this build")
        export_session_dialog(self)

    def _remember(self, path: str) -> None:
        st.add_recent(self.settings, path)
        self._refresh_recent()

    def _refresh_recent(self) -> None:
        self.recent_menu.clear()
        files = st.recent_files(self.settings)
        for p in files:
            self.recent_menu.addAction(p, lambda p=p: self.open_path(p))
        self.recent_menu.setEnabled(bool(files))

    # --- layout -------------------------------------------------------------------------
    def restore_layout(self) -> None:
        g = self.settings.value("MainWindow/geometry")
        s = self.settings.value("MainWindow/state")
        if g is not None:
            self.restoreGeometry(g)
        name = self.settings.value("Layouts/current") or "pilot"
        if s is None or not self.restoreState(s):
            from .layouts import apply_default
            apply_default(self, name)
        self.layout_name = name
        if name in self.layout_actions:
            self.layout_actions[name].setChecked(True)

    def set_layout(self, name: str) -> None:
        """View > Layout: Pilot, Labelling or Review (each remembered as the user left it)."""
        from .layouts import switch
        switch(self, name)
        self.layout_actions[name].setChecked(True)
        self.statusBar().showMessage(f"{name.capitalize()} layout", 3000)

    def reset_layout(self) -> None:
        from .layouts import reset
        reset(self)

    def resizeEvent(self, ev) -> None:
        super().resizeEvent(ev)
        if self.help.isVisible():
            self.help.setGeometry(self.rect())

    def closeEvent(self, ev) -> None:
        self.timeline.pause()
        for w in list(self.workers):
            w.cancel()
            w.wait(5000)
        self.save_layout()
        self.live.stop()
        self.proposal_panel.close_live()
        self.segment_panel.close_live()
        self.set_session(None)   # views let go first, then the session file is closed
        if self.scene3d is not None:
            self.scene3d.plotter.close()
        super().closeEvent(ev)


def settle_heap() -> None:
    """Collect once, then move everything alive into the permanent generation (gc.freeze). The window,
    Qt wrappers and a session's indexes are a few hundred thousand long-lived objects; without this a
    full collection walks them all every few seconds of playback and stalls display and live work for
    100-170 ms (measured with benchmarks/bench_live_segments.py on this 2-core machine)."""
    gc.collect()
    gc.freeze()
