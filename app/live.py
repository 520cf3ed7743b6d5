"""The window's side of a live dive: File > Connect… opens a link to a vehicle (Zenoh, rmw_zenoh's
layout), records every ping into a new session as it arrives, and shows the newest ping while the pilot
may scrub back (End returns to the live head). The status bar says the link state, rate, gaps, drops,
the recording's size and the disk space left. The pilot's tools live here too: marks (M), measure (D),
snapshot, HUD."""

from __future__ import annotations

import time
from collections import deque
from pathlib import Path

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

from sonardesk.core.live.dive import LiveDive, new_live_session
from sonardesk.core.live.pipeline import LatestOnly
from sonardesk.core.live.rmw_zenoh import DEFAULT_ENDPOINT
from sonardesk.core.session import AddMark, mounting_from_user


class ViewFeeder(LatestOnly):
    """The display's consumer: keeps the newest ping for the GUI thread and starts mapping it for the view
    on the view's own pool at once (on the recorder's thread), so the GUI thread only uploads and paints."""

    def __init__(self, notify, view, session, following=lambda: True):
        super().__init__(notify)
        self.view, self.session, self.following = view, session, following

    def offer(self, frame_idx: int, item) -> bool:
        if self.following():                  # reviewing an older ping: the newest is not shown, not mapped
            self.view.prefetch_frame(self.session.frames[frame_idx])
        return super().offer(frame_idx, item)


class LiveController(QtCore.QObject):
    poke = QtCore.Signal()                   # from the recorder's thread: a ping is ready for the display
    state_changed = QtCore.Signal(str)

    def __init__(self, window):
        super().__init__(window)
        self.window = window
        self.dive: LiveDive | None = None
        self.display: LatestOnly | None = None
        self.following = True
        self.display_latency_ms: deque[float] = deque(maxlen=2000)
        self.shown = 0
        self._setting_index = False
        self._stop_reported = False
        self._nav_announced = 0.0
        self.poke.connect(self._show_newest, QtCore.Qt.QueuedConnection)
        self.status = QtWidgets.QLabel("")
        self.status.setObjectName("liveStatus")
        window.statusBar().addPermanentWidget(self.status)
        self.timer = QtCore.QTimer(self, interval=500, timeout=self._refresh_status)

    # --- start / stop ------------------------------------------------------------------
    def start(self, out: str, address: str = DEFAULT_ENDPOINT, sonar_topic: str | None = None,
              nav_topic: str | None = None, mounting=None, sonar=None) -> None:
        self.stop()
        from sonardesk.core.live.dive import check_address
        address = check_address(address)
        s = new_live_session(out, mounting=mounting, sonar=sonar)
        self.window.set_session(s)
        self.display = ViewFeeder(self.poke.emit, self.window.sonar_view, s, lambda: self.following)
        self.dive = LiveDive(s, address, sonar_topic or None, nav_topic or None, mounting, sonar=sonar)
        s.recording = True
        s.live_pipeline = self.dive.pipeline      # the panels' live workers attach here (every ping, not every shown one)
        self.dive.pipeline.attach("display", self.display)
        s.events.current_frame.connect(self._on_scrub)
        self.following = True
        self._stop_reported = False
        self.display_latency_ms.clear()
        self.shown = 0
        self.timer.start()
        self._refresh_status()

    def stop(self) -> dict | None:
        if self.dive is None:
            return None
        rec = self.dive.close()
        s = self.dive.session
        s.recording = False
        s.live_pipeline = None
        st = self.dive.link.state()
        s.store.set_json("live", {"address": st["address"], "sonar_topic": st["sonar_topic"], "nav_topic": st["nav_topic"],
                                  "skipped": st["skip_reasons"], "gaps": {t["topic"]: t["gaps"] for t in st["topics"]}})
        s.announce_live(len(s), True)
        try:
            s.events.current_frame.disconnect(self._on_scrub)
        except (TypeError, ValueError, RuntimeError):
            pass
        self.dive = None
        self.timer.stop()
        self.status.setText(f"recording ended: {rec['recorded']} pings in {s.path.name}")
        self.state_changed.emit("disconnected")
        return rec

    @property
    def live(self) -> bool:
        return self.dive is not None

    # --- the display consumer (GUI thread) -------------------------------------------------
    def _show_newest(self) -> None:
        if self.dive is None or self.display is None:
            return
        item = self.display.take()
        if item is None:
            return
        idx, _frame = item
        s = self.dive.session
        now = time.monotonic()
        nav_due = now - self._nav_announced > 1.0        # the track's views (3D pane, map) redraw at 1 Hz, not 20
        if nav_due:
            self._nav_announced = now
        s.announce_live(len(s), nav_due)
        if self.following:
            self._setting_index = True
            try:
                s.current_index = idx
            finally:
                self._setting_index = False
            arrival = self.dive.arrivals.get(idx)
            if arrival is not None:
                self.display_latency_ms.append((time.time_ns() - arrival) / 1e6)
            self.shown += 1

    def _on_scrub(self, idx: int) -> None:
        if not self._setting_index and self.dive is not None and idx < len(self.dive.session) - 1:
            self.following = False            # the pilot looks back; the recording goes on

    def go_live(self) -> None:
        s = self.window.session
        if s is None:
            return
        self.following = True
        self._setting_index = True
        try:
            s.current_index = len(s) - 1
        finally:
            self._setting_index = False

    # --- status ------------------------------------------------------------------------
    def state(self) -> dict | None:
        if self.dive is None:
            return None
        st = self.dive.state()
        lat = np.array(self.display_latency_ms)
        st["latency_ms_p50"] = float(np.percentile(lat, 50)) if lat.size else None
        st["latency_ms_p99"] = float(np.percentile(lat, 99)) if lat.size else None
        st["shown"] = self.shown
        st["following"] = self.following
        return st

    def _refresh_status(self) -> None:
        st = self.state()
        if st is None:
            return
        rec = st["recording"]
        sonar = next((t for t in st["topics"] if t["topic"] == st["sonar_topic"]), None)
        drops = sum(c.get("dropped", 0) for c in st["consumers"].values())
        head = "● LIVE" if st["connected"] else "○ NO LINK"
        txt = (f"{head} {st['address']} · {sonar['rate_hz'] if sonar else 0:.1f} Hz · {rec['recorded']} pings · "
               f"{rec['size_bytes'] / 2**20:.1f} MB · {rec['disk_free_bytes'] / 2**30:.1f} GB free · "
               f"gaps {sum(t['gaps'] for t in st['topics'])} · drops {drops} · skipped {st['skipped']}")
        if not st["following"]:
            txt += " · reviewing (End: live)"
        problems = list(st["problems"].values()) + ([rec["stopped"]] if rec["stopped"] else [])
        if problems:
            txt += " · " + "; ".join(problems)
        self.status.setText(txt)
        self.status.setStyleSheet("color: #b00020" if problems else "")
        if rec["stopped"] and not self._stop_reported:
            self._stop_reported = True
            self.window.show_error(rec["stopped"])


class ConnectDialog(QtWidgets.QDialog):
    """Address, the topics found on it, navigation topic, the sonar's mounting and the recording's file."""

    def __init__(self, parent, default_out: str):
        super().__init__(parent)
        self.setWindowTitle("Connect to a vehicle")
        self.address = QtWidgets.QLineEdit(DEFAULT_ENDPOINT)
        self.find_btn = QtWidgets.QPushButton("Find topics")
        self.sonar = QtWidgets.QComboBox(editable=True)
        self.nav = QtWidgets.QComboBox(editable=True)
        for c in (self.sonar, self.nav):
            c.addItem("")
            c.lineEdit().setPlaceholderText("the first that appears")
        from sonardesk.core.sonar.presets import PRESETS
        self.sonar_model = QtWidgets.QComboBox()
        self.sonar_model.addItem("unknown (from the stream)", None)
        for k, spec in PRESETS.items():
            self.sonar_model.addItem(spec.model, k)
        self.tilt = QtWidgets.QDoubleSpinBox(minimum=-90, maximum=90, decimals=1, suffix=" ° down")
        self.offset = QtWidgets.QLineEdit("0, 0, 0")
        self.out = QtWidgets.QLineEdit(default_out)
        self.found = QtWidgets.QLabel("")
        self.found.setWordWrap(True)
        form = QtWidgets.QFormLayout(self)
        row = QtWidgets.QHBoxLayout()
        row.addWidget(self.address, 1)
        row.addWidget(self.find_btn)
        form.addRow("Vehicle (tcp/… Zenoh, ws://… Foxglove) or bag", row)
        form.addRow("", self.found)
        form.addRow("Sonar topic", self.sonar)
        form.addRow("Navigation topic", self.nav)
        form.addRow("Sonar", self.sonar_model)
        form.addRow("Sonar tilt", self.tilt)
        form.addRow("Sonar offset (fwd, stbd, down m)", self.offset)
        form.addRow("Record into", self.out)
        bb = QtWidgets.QDialogButtonBox(QtWidgets.QDialogButtonBox.Ok | QtWidgets.QDialogButtonBox.Cancel)
        bb.button(QtWidgets.QDialogButtonBox.Ok).setText("Connect and record")
        bb.accepted.connect(self.accept)
        bb.rejected.connect(self.reject)
        form.addRow(bb)
        self.find_btn.clicked.connect(self.find_topics)

    def find_topics(self) -> list[dict]:
        from sonardesk.core.live.dive import link_for
        try:
            link = link_for(self.address.text())(self.address.text())
        except ValueError as e:
            self.found.setText(str(e))
            return []
        try:
            QtWidgets.QApplication.setOverrideCursor(QtCore.Qt.WaitCursor)
            time.sleep(0.3)
            topics = link.discover(1.0)
        finally:
            QtWidgets.QApplication.restoreOverrideCursor()
            link.close()
        for combo, role in ((self.sonar, "sonar"), (self.nav, "navigation")):
            keep = combo.currentText()
            combo.clear()
            combo.addItem("")
            combo.addItems([t["topic"] for t in topics if t["role"] == role])
            combo.setCurrentText(keep)
        self.found.setText("; ".join(f"{t['topic']} ({t['type'].rsplit('/', 1)[-1]})" for t in topics)
                           or f"nothing found at {self.address.text()}")
        return topics

    def values(self) -> dict:
        try:
            xyz = tuple(float(v) for v in self.offset.text().split(","))
            assert len(xyz) == 3
        except (ValueError, AssertionError):
            raise ValueError(f"sonar offset {self.offset.text()!r}: expected forward, starboard, down in metres") from None
        return {"address": self.address.text(), "sonar_topic": self.sonar.currentText().strip() or None,
                "nav_topic": self.nav.currentText().strip() or None, "out": self.out.text(),
                "mounting": mounting_from_user(xyz, self.tilt.value()), "sonar": self.sonar()}

    def sonar(self):
        from sonardesk.core.sonar.presets import PRESETS
        k = self.sonar_model.currentData()
        return PRESETS[k] if k else None


def install(window) -> LiveController:
    """File > Connect / Disconnect, End to the live head, the pilot's tools and the HUD."""
    from sonardesk.widgets.marks_panel import MarksPanel
    from sonardesk.widgets.pilot_tools import MarksOverlay, MeasureOverlay
    from sonardesk.widgets.sonar_hud import SonarHud
    live = LiveController(window)
    window.live = live
    view = window.sonar_view
    window.measure = view.add_overlay(MeasureOverlay())
    window.measure.measured.connect(lambda t: window.statusBar().showMessage(f"measured: {t}", 15000))
    window.marks_overlay = view.add_overlay(MarksOverlay())
    window.marks_panel = MarksPanel()
    window.add_panel("Marks", window.marks_panel)
    from sonardesk.widgets.link_panel import LinkPanel
    window.link_panel = LinkPanel(live.state)
    window.add_panel("Link", window.link_panel)
    window.marks_panel.measure_mode_changed.connect(lambda m: toggle_measure(window, m))
    window.marks_panel.altitude_changed.connect(lambda a: setattr(window.measure, "altitude", a))
    window.hud = SonarHud(view.glw)
    window.hud.live_state = live.state
    window.hud.show()
    window.views_extra = [window.hud]
    window._hover = (float("nan"), float("nan"))
    view.hovered.connect(lambda r, th: setattr(window, "_hover", (r, th)))

    def on_session(s):
        window.hud.set_session(s)
        window.marks_overlay.reload()
        if s is not None:
            s.events.marks_changed.connect(window.marks_overlay.reload)

    window.session_changed.connect(on_session)
    return live


def connect_dialog(window) -> None:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    folder = Path(window.session.path).parent if window.session is not None else Path.home()
    d = ConnectDialog(window, str(folder / f"dive-{stamp}.sonardesk"))
    window._connect_dialog = d
    if d.exec() != QtWidgets.QDialog.Accepted:
        return
    try:
        v = d.values()
        window.live.start(v["out"], v["address"], v["sonar_topic"], v["nav_topic"], v["mounting"], v["sonar"])
    except (ValueError, OSError) as e:
        window.show_error(e)


def drop_mark(window) -> None:
    s, (r, th) = window.session, window._hover
    if s is None or not len(s) or not window.sonar_view.inside(r, th):
        window.statusBar().showMessage("put the cursor on the fan to drop a mark", 5000)
        return
    cmd = AddMark(s.current_index, r, th)
    s.commands.push(cmd)
    m = next(m for m in s.marks() if m.id == cmd.mark_id)
    where = "" if m.xyz is None else f" at N {m.xyz[0]:.2f} E {m.xyz[1]:.2f} m, depth {m.xyz[2]:.2f} m"
    window.statusBar().showMessage(f"mark {m.name} dropped on ping {m.frame_idx + 1}{where}", 10000)


def toggle_measure(window, mode: str | None = None) -> None:
    m = window.measure
    if mode is not None:
        m.set_mode(mode)
        m.active = True
    else:
        m.active = not m.active
        m.clear()
    if m.active and window.drawing.active:          # one tool on the view at a time
        window.drawing.overlay.end()
    window.statusBar().showMessage(f"measure ({m.mode}): click points on the fan; D ends" if m.active
                                   else "measure off", 8000)


def snapshot(window, path: str | None = None) -> str | None:
    if path is None:
        path, _ = QtWidgets.QFileDialog.getSaveFileName(window, "Snapshot", "snapshot.png", "PNG (*.png)")
        if not path:
            return None
    window.sonar_view.grab().save(path)
    window.statusBar().showMessage(f"snapshot saved to {path}", 8000)
    return path


def build_menu(window, fm: QtWidgets.QMenu, before: QtGui.QAction) -> None:
    a = QtGui.QAction("&Connect to a vehicle…", window, shortcut=QtGui.QKeySequence("Ctrl+L"),
                      triggered=lambda: connect_dialog(window))
    b = QtGui.QAction("&Disconnect (end recording)", window, triggered=window.live.stop)
    c = QtGui.QAction("S&napshot to PNG…", window, shortcut=QtGui.QKeySequence("Ctrl+Shift+P"),
                      triggered=lambda: snapshot(window))
    from .video_export import export_dialog
    d = QtGui.QAction("Export &video (MP4)…", window, triggered=lambda: export_dialog(window))
    for act in (a, b, c, d):
        fm.insertAction(before, act)
    from .live_priority import build_priority_menu
    fm.insertMenu(before, build_priority_menu(window, fm))
    fm.insertSeparator(before)
    window.act_connect, window.act_disconnect = a, b
