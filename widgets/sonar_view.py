"""The sonar view: the current frame as a fan (or the raw polar image), gain/contrast and colormap,
range rings and bearing lines, hover readout, and overlay layers that other panels add.

View coordinates are metres in the sonar frame (starboard right, forward up) in fan mode, and
(beam index, range m) in polar mode; overlays ask `to_view`/`from_view` and never care which.
"""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtGui, QtWidgets

from sonardesk.core.session import Session
from sonardesk.core.sonar import PolarFrame
from sonardesk.core.sonar.ping_filters import PingFilter
from sonardesk.core.sonar.geometry import FanGeometry, fan_geometry_for, polar_to_sonar, sonar_to_world

from .overlay_layer import OverlayLayer  # noqa: F401  (overlays import it from here)
from .display import CENTI_DB, DisplayMapper, auto_levels, display_values, to_display_unit
from .frame_prefetch import FramePrefetch

pg.setConfigOptions(imageAxisOrder="row-major", antialias=False)

LEGEND = ("<b>Segments</b>: <span style='color:#ddd'>━</span> class colour = labelled, "
          "<span style='color:#c8c8c8'>━</span> grey = unlabelled, ┅ dashed = suggested or propagated (Enter accepts), "
          "<span style='color:#fff'><b>━</b></span> white = selected. "
          "<b>Ground truth</b>: <span style='color:#3cff5a'>○</span> visible feature, "
          "<span style='color:#a0a0a0'>✕</span> hidden feature, ┈ dotted = mask, ╌ dashed = box. "
          "<b>Features</b>: <span style='color:#ffb000'>◎</span> being clicked, "
          "<span style='color:#009e73'>✕</span> accepted.")
COLORMAPS = ["grey", "inferno", "viridis", "CET-L3"]   # CET-L3: the orange/copper "sonar" look
MAX_FAN_PIXELS = 1_500_000


class SonarView(QtWidgets.QWidget):
    """Shows `session.current_frame()`; follows session.events.current_frame."""

    hovered = QtCore.Signal(float, float)        # r, theta under the mouse (NaN outside)
    clicked = QtCore.Signal(float, float, object)  # r, theta, QMouseEvent modifiers
    right_clicked = QtCore.Signal(float, float)
    # a left drag while capture_drag is set (the brush's stroke, a split's bent cut): "start" (where the
    # button went down), then "move" as the mouse goes, then "finish"; r, theta, modifiers. Otherwise a
    # drag pans the view
    dragged = QtCore.Signal(str, float, float, object)

    def __init__(self, session: Session | None = None, parent=None):
        super().__init__(parent)
        self.session: Session | None = None
        self.frame: PolarFrame | None = None
        self.geometry: FanGeometry | None = None
        self.polar_mode = False
        self.log_scale = True
        self._levels_set = False
        self._budget = 400_000
        self.overlays: list[OverlayLayer] = []
        self.frame_cost_ms = 0.0
        self.capture_drag = False

        self.glw = pg.GraphicsLayoutWidget()
        self.plot = self.glw.addPlot(row=0, col=0)
        self.plot.setAspectLocked(True)
        self.plot.showGrid(False, False)
        self.plot.setLabel("bottom", "starboard", units="m")
        self.plot.setLabel("left", "forward", units="m")
        self.plot.setMenuEnabled(False)          # pyqtgraph's developer menu is not for sonar users
        self.plot.vb.setMenuEnabled(False)
        self._view_ranges: dict[bool, list] = {}  # per mode (fan / polar): its own zoom and pan
        self.image = pg.ImageItem(axisOrder="row-major")
        self.plot.addItem(self.image)
        # The histogram/levels widget works on a proxy holding the polar display values; the shown
        # image is already mapped to 8-bit colour indices (see DisplayMapper).
        self.mapper = DisplayMapper()
        self._hist_proxy = pg.ImageItem(axisOrder="row-major")
        self.hist = pg.HistogramLUTItem()
        self.hist.setImageItem(self._hist_proxy)
        self.hist.gradient.loadPreset("grey")
        self.hist.sigLevelsChanged.connect(self._levels_changed)
        self.hist.sigLookupTableChanged.connect(self._lut_changed)
        self.hist.vb.setMenuEnabled(False)
        self.glw.addItem(self.hist, row=0, col=1)
        self._lut_changed()
        self._proxy_age = 0
        # the next frame is fetched, mapped and remapped off the GUI thread while this one is shown
        self._prefetch = FramePrefetch()
        self.destroyed.connect(lambda *_: self._prefetch.shutdown())
        self._grid_items: list = []

        self.readout = QtWidgets.QLabel("—")
        self.readout.setObjectName("readout")
        self.readout.setTextInteractionFlags(QtCore.Qt.TextSelectableByMouse)
        self.mode_box = QtWidgets.QCheckBox("Polar (range × beam)")
        self.log_box = QtWidgets.QCheckBox("Log (dB)")
        self.log_box.setChecked(True)
        self.grid_box = QtWidgets.QCheckBox("Rings")
        self.grid_box.setChecked(True)
        self.cmap_box = QtWidgets.QComboBox()
        self.cmap_box.addItems(COLORMAPS)
        self.auto_btn = QtWidgets.QPushButton("Auto levels")
        self.ping_filter, self.auto_gain = PingFilter(), False
        self.filter_box = QtWidgets.QComboBox()
        self.filter_box.addItems(["no filter", "average 4 pings", "persistence 8 pings"])
        self.filter_box.currentIndexChanged.connect(lambda i: self.set_ping_filter(
            PingFilter(("none", "average", "persistence")[i], (1, 4, 8)[i])))
        self.north_up, self._psi = False, 0.0
        self.north_box = QtWidgets.QCheckBox("North up")       # off: heading up (the boresight points up)
        self.north_box.toggled.connect(self.set_north_up)
        self.gain_box = QtWidgets.QCheckBox("Auto gain")
        self.gain_box.toggled.connect(lambda on: (setattr(self, "auto_gain", on), self.auto_levels()))
        bar = QtWidgets.QHBoxLayout()
        for w in (self.mode_box, self.log_box, self.grid_box, QtWidgets.QLabel("Colormap"), self.cmap_box, self.auto_btn):
            bar.addWidget(w)
        bar.addStretch(1)
        bar2 = QtWidgets.QHBoxLayout()              # a second row: the window stays laptop-narrow
        for w in (self.filter_box, self.gain_box, self.north_box):
            bar2.addWidget(w)
        bar2.addStretch(1)
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addLayout(bar)
        lay.addLayout(bar2)
        lay.addWidget(self.glw, 1)
        self.legend = QtWidgets.QLabel(LEGEND)
        self.legend.setObjectName("overlayLegend")
        self.legend.setWordWrap(True)
        self.legend.setStyleSheet("color: #444; font-size: 11px")
        lay.addWidget(self.legend)
        lay.addWidget(self.readout)

        self.mode_box.toggled.connect(self.set_polar_mode)
        self.log_box.toggled.connect(self.set_log_scale)
        self.grid_box.toggled.connect(lambda _: self._draw_grid())
        self.cmap_box.currentTextChanged.connect(self.set_colormap)
        self.auto_btn.clicked.connect(self.auto_levels)
        self._mouse_proxy = pg.SignalProxy(self.plot.scene().sigMouseMoved, rateLimit=60, slot=self._on_mouse_moved)
        self.plot.scene().sigMouseClicked.connect(self._on_mouse_clicked)
        self._pan_drag, self.plot.vb.mouseDragEvent = self.plot.vb.mouseDragEvent, self._on_mouse_drag
        self.plot.vb.sigRangeChanged.connect(self._on_range_changed)
        self._resize_timer = QtCore.QTimer(self, singleShot=True, interval=150, timeout=self._refit_budget)
        self.set_session(session)

    # --- session -----------------------------------------------------------------------
    def set_session(self, session: Session | None) -> None:
        if self.session is not None:
            self.session.events.current_frame.disconnect(self._on_current_frame)
        self.session = session
        self._levels_set = False
        self.geometry = None
        self._view_ranges = {}
        self.readout.setText("—")
        if session is not None:
            session.events.current_frame.connect(self._on_current_frame)
        if not self.polar_mode:
            self.plot.setLabel("left", self._forward_label(), units="m")
        self.show_frame(session.current_frame() if session is not None and len(session) else None, fit=True)

    def _forward_label(self) -> str:
        """A downward profiler's boresight points at the seabed: its fan's 'forward' is down."""
        return "down" if self.session is not None and self.session.spec.kind == "profiler" else "forward"

    def _on_current_frame(self, idx: int) -> None:
        if self.session is not None:
            self.show_frame(self.session.frames[idx])

    # --- overlays ---------------------------------------------------------------------
    def add_overlay(self, layer: OverlayLayer) -> OverlayLayer:
        self.overlays.append(layer)
        layer.attach(self)
        layer.update(self.frame)
        return layer

    def remove_overlay(self, layer: OverlayLayer) -> None:
        if layer in self.overlays:
            layer.detach()
            self.overlays.remove(layer)

    # --- coordinates ------------------------------------------------------------------
    def to_view(self, r, theta) -> tuple[np.ndarray, np.ndarray]:
        """(range m, bearing rad) -> view coordinates of the current mode."""
        r, theta = np.asarray(r, float), np.asarray(theta, float)
        if self.polar_mode and self.frame is not None:
            beam = np.interp(theta, self.frame.bearings, np.arange(self.frame.n_beams))
            return beam + 0.5, r
        x, y = r * np.sin(theta), r * np.cos(theta)
        if self.north_up:          # the boresight's heading psi: x east, y north
            c, s = np.cos(self._psi), np.sin(self._psi)
            return x * c + y * s, -x * s + y * c
        return x, y

    def from_view(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        x, y = np.asarray(x, float), np.asarray(y, float)
        if self.polar_mode and self.frame is not None:
            theta = np.interp(x - 0.5, np.arange(self.frame.n_beams), self.frame.bearings)
            return y, theta
        if self.north_up:
            c, s = np.cos(self._psi), np.sin(self._psi)
            x, y = x * c - y * s, x * s + y * c
        return np.hypot(x, y), np.arctan2(x, y)

    def inside(self, r: float, theta: float) -> bool:
        f = self.frame
        if f is None:
            return False
        hb = (f.bearings[-1] - f.bearings[0]) / max(f.n_beams - 1, 1) / 2
        hr = (f.ranges[-1] - f.ranges[0]) / max(f.n_bins - 1, 1) / 2
        return bool(f.bearings[0] - hb <= theta <= f.bearings[-1] + hb and f.ranges[0] - hr <= r <= f.ranges[-1] + hr)

    # --- drawing ----------------------------------------------------------------------
    def show_frame(self, frame: PolarFrame | None, fit: bool = False) -> None:
        t0 = QtCore.QElapsedTimer()
        t0.start()
        new_axes = (frame is not None and (self.frame is None or frame.n_beams != self.frame.n_beams
                    or frame.n_bins != self.frame.n_bins or not np.array_equal(frame.ranges, self.frame.ranges)
                    or not np.array_equal(frame.bearings, self.frame.bearings)))
        self.frame = frame
        if frame is None:
            self.image.clear()
            for ov in self.overlays:
                ov.update(None)
            return
        if self.auto_gain:
            self._levels_set = False                 # each ping sets its own levels (the gain follows the scene)
        if not self._levels_set or self._proxy_age >= 10:
            vals = display_values(frame.intensity[::2, ::2], self.log_scale)
            if not self._levels_set:
                # linear counts are heavy-tailed: a 99.9 % top level leaves the floor black; at the 90th
                # percentile the floor reads and the brightest tenth (the objects) saturates, as a gain knob would
                lv = auto_levels(vals, 35.0, 99.9) if self.log_scale else auto_levels(vals, 2.0, 90.0)
                self.mapper.set(log=self.log_scale, levels=lv)
                self._label_levels_axis()
            self._hist_proxy.setImage(vals, autoLevels=False, levels=self.mapper.levels)
            if not self._levels_set:
                self.hist.setLevels(*self.mapper.levels)
                self.hist.setHistogramRange(*auto_levels(vals, 0.0, 100.0))
                self._levels_set = True
            self._proxy_age = 0
        self._proxy_age += 1
        if not self.polar_mode and (self.geometry is None or new_axes):
            self.geometry = fan_geometry_for(frame.bearings, frame.ranges, self._budget)
        shown = self._prefetch.take(frame.index, self._render_key()) if frame.index is not None else None
        if shown is None:
            shown = self._prepare(frame, self._render_key())
        if self.polar_mode:
            dr = (frame.ranges[-1] - frame.ranges[0]) / max(frame.n_bins - 1, 1)
            self.image.setImage(shown, autoLevels=False, levels=(0, 255))
            self.image.setRect(QtCore.QRectF(0, frame.ranges[0] - dr / 2, frame.n_beams, dr * frame.n_bins))
        else:
            g = self.geometry
            self.image.setImage(shown, autoLevels=False, levels=(0, 255))
            T = QtGui.QTransform(g.resolution, 0, 0, -g.resolution, g.y_min, g.x_max)
            psi = self._heading(frame)
            if self.north_up:
                c, s_ = np.cos(psi), np.sin(psi)
                T = T * QtGui.QTransform(c, -s_, s_, c, 0, 0)
                if psi != self._psi:
                    self._psi = psi
                    self._draw_grid()                 # the rings' labels and bearing lines turn with the fan
            self.image.setTransform(T)
        self._schedule_prefetch(frame)
        if new_axes or fit:
            self._draw_grid()
            self.plot.autoRange(padding=0.02)
        for ov in self.overlays:
            ov.update(frame)
        self.frame_cost_ms = t0.nsecsElapsed() / 1e6

    def _heading(self, frame: PolarFrame) -> float:
        """The boresight's heading (rad, clockwise from north): vehicle yaw plus the mounting's yaw."""
        s = self.session
        pose = s.pose_of_frame(frame.index) if self.north_up and s is not None and frame.index is not None else None
        return 0.0 if pose is None else float(pose.rpy[2] + frame.mounting.rpy[2])

    def set_north_up(self, on: bool) -> None:
        self.north_up, self._psi = bool(on), 0.0
        self.plot.setLabel("bottom", "east" if on else "starboard", units="m")
        self.plot.setLabel("left", "north" if on else "forward", units="m")
        self.show_frame(self.frame, fit=True)

    # --- prefetch of the next frame ---------------------------------------------------------
    def _render_key(self) -> tuple:
        return (self.polar_mode, id(self.geometry), self.mapper.log, self.mapper.levels, self.ping_filter)

    def set_ping_filter(self, f: PingFilter) -> None:
        self.ping_filter = f
        self.show_frame(self.frame)

    def _prepare(self, frame: PolarFrame, key: tuple) -> np.ndarray | None:
        if key != self._render_key():
            return None
        pf, s = key[-1], self.session
        a = frame.intensity if not (pf.active and s is not None and frame.index is not None) else \
            pf.apply(pf.window(s.frames, frame.index))
        idx8 = self.mapper(a)
        return idx8 if key[0] else self.geometry.remap(idx8)

    @property
    def prefetch_hits(self) -> int:
        return self._prefetch.hits

    def prefetch_frame(self, frame: PolarFrame) -> None:
        """Map a frame about to be shown (a live ping) on the view's pool; safe from any thread."""
        if frame.index is not None:
            key = self._render_key()
            self._prefetch.submit(frame.index, key, lambda: self._prepare(frame, key))

    def _schedule_prefetch(self, frame: PolarFrame) -> None:
        s = self.session
        if s is None or frame.index is None or frame.index + 1 >= len(s):
            return
        nxt, key = frame.index + 1, self._render_key()
        if self._prefetch.pending_for(nxt, key):
            return                           # a live ping already being mapped (the display's feeder): not twice
        self._prefetch.submit(nxt, key, lambda: self._prepare(s.frames[nxt], key))

    def set_polar_mode(self, on: bool) -> None:
        if bool(on) == self.polar_mode and self.frame is not None:
            return
        self._view_ranges[self.polar_mode] = self.plot.vb.viewRange()
        self.polar_mode = bool(on)
        self.image.resetTransform()
        self.plot.setAspectLocked(not on)
        self.plot.setLabel("bottom", "beam" if on else "starboard", units=None if on else "m")
        self.plot.setLabel("left", "range" if on else self._forward_label(), units="m")
        self.mode_box.blockSignals(True)
        self.mode_box.setChecked(self.polar_mode)
        self.mode_box.blockSignals(False)
        f = self.frame
        self.frame = None
        self.show_frame(f, fit=True)
        kept = self._view_ranges.get(self.polar_mode)
        if kept is not None and f is not None:          # each mode comes back as the user left it
            self.plot.vb.setRange(xRange=kept[0], yRange=kept[1], padding=0)

    def _levels_changed(self, *_) -> None:
        lo, hi = self.hist.getLevels()
        if (lo, hi) != self.mapper.levels:
            self.mapper.set(levels=(lo, hi))
            if self.frame is not None:
                self.show_frame(self.frame)

    def _label_levels_axis(self) -> None:
        """The levels bar reads in dB (log) or counts (linear), the readout's units."""
        self.hist.axis.setScale(1.0 / CENTI_DB if self.log_scale else 1.0)
        self.hist.axis.setLabel("dB" if self.log_scale else "counts")

    def _lut_changed(self, *_) -> None:
        self.image.setLookupTable(self.hist.gradient.getLookupTable(256, alpha=False))

    def set_log_scale(self, on: bool) -> None:
        self.log_scale = bool(on)
        self._levels_set = False
        self.show_frame(self.frame)

    def set_colormap(self, name: str) -> None:
        if name in ("grey", "inferno", "viridis"):
            self.hist.gradient.loadPreset(name if name != "grey" else "grey")
        else:
            cmap = pg.colormap.get(name)
            self.hist.gradient.setColorMap(cmap)

    def auto_levels(self) -> None:
        self._levels_set = False
        self.show_frame(self.frame)

    def _draw_grid(self) -> None:
        from .sonar_grid import draw_grid
        draw_grid(self)

    # --- display budget: never remap at more pixels than are shown -----------------------
    def resizeEvent(self, ev) -> None:
        super().resizeEvent(ev)
        self._resize_timer.start()

    def _on_range_changed(self, *_) -> None:
        self._resize_timer.start()

    def shown_pixels(self) -> int:
        vb = self.plot.vb
        rect = vb.sceneBoundingRect()
        dpr = self.devicePixelRatioF()
        screen = max(rect.width() * rect.height() * dpr * dpr, 1.0)
        g = self.geometry
        if g is None or self.polar_mode:
            return int(screen)
        (x0, x1), (y0, y1) = vb.viewRange()
        fan_w, fan_h = g.width * g.resolution, g.height * g.resolution
        visible = max((min(x1, g.y_min + fan_w) - max(x0, g.y_min)) * (min(y1, g.x_max) - max(y0, g.x_max - fan_h)), 1e-9)
        zoom = max(fan_w * fan_h / visible, 1.0)
        return int(screen * zoom)

    def _refit_budget(self) -> None:
        budget = int(min(MAX_FAN_PIXELS, max(self.shown_pixels(), 20_000)))
        if abs(budget - self._budget) > 0.2 * self._budget:
            self._budget = budget
            if self.frame is not None and not self.polar_mode:
                self.geometry = fan_geometry_for(self.frame.bearings, self.frame.ranges, budget)
                self.show_frame(self.frame)

    # --- mouse ------------------------------------------------------------------------
    def _on_mouse_moved(self, evt) -> None:
        pos = evt[0]
        if self.frame is None or not self.plot.sceneBoundingRect().contains(pos):
            return
        r, th = self._scene_to_polar(pos)
        self.hovered.emit(r, th)
        self.readout.setText(self.describe(r, th))

    def describe(self, r: float, th: float) -> str:
        f = self.frame
        if f is None or not self.inside(r, th):
            return "outside the fan"
        bi = int(np.clip(np.rint(np.interp(r, f.ranges, np.arange(f.n_bins))), 0, f.n_bins - 1))
        be = int(np.clip(np.rint(np.interp(th, f.bearings, np.arange(f.n_beams))), 0, f.n_beams - 1))
        val = f.intensity[bi, be]
        txt = f"r {r:6.2f} m   θ {np.degrees(th):+6.1f}°   bin {bi} beam {be}   I {val}"
        if self.log_scale:
            txt += f" ({to_display_unit(float(display_values(np.array([[val]]), True)[0, 0]), True):.1f} dB)"
        s = self.session
        if s is not None and f.index is not None and len(s.nav):
            pose = s.pose_of_frame(f.index)
            w = sonar_to_world(polar_to_sonar(r, th, 0.0), pose, f.mounting)
            txt += f"   world N {w[0]:.2f} E {w[1]:.2f} m (φ=0)"
        return txt

    def _on_mouse_drag(self, ev, axis=None) -> None:
        """The view box's drag: a pan, or the tool's drag while capture_drag is set (the left button only;
        the wheel still zooms and the right button's drag still scales)."""
        if not self.capture_drag or ev.button() != QtCore.Qt.LeftButton or self.frame is None or axis is not None:
            return self._pan_drag(ev, axis)
        ev.accept()
        if ev.isStart():
            self.dragged.emit("start", *self._scene_to_polar(ev.buttonDownScenePos()), ev.modifiers())
        self.dragged.emit("finish" if ev.isFinish() else "move", *self._scene_to_polar(ev.scenePos()), ev.modifiers())

    def _scene_to_polar(self, pos) -> tuple[float, float]:
        p = self.plot.vb.mapSceneToView(pos)
        r, th = self.from_view(p.x(), p.y())
        return float(r), float(th)

    def _on_mouse_clicked(self, ev) -> None:
        if self.frame is None or ev.button() not in (QtCore.Qt.LeftButton, QtCore.Qt.RightButton):
            return
        r, th = self._scene_to_polar(ev.scenePos())
        if not self.inside(r, th):
            return
        if ev.button() == QtCore.Qt.RightButton:
            self.right_clicked.emit(r, th)
        else:
            self.clicked.emit(r, th, ev.modifiers())
