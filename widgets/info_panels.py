"""Side panels: the session summary and the current frame's metadata."""

from __future__ import annotations


import numpy as np
from PySide6 import QtCore, QtWidgets

from sonardesk.core.session import Session
from sonardesk.core.session.ground_truth import GroundTruth

from .labels import frame_label, utc


class SessionInfoPanel(QtWidgets.QWidget):
    def __init__(self, session: Session | None = None, parent=None):
        super().__init__(parent)
        self.session: Session | None = None
        self.tree = QtWidgets.QTreeWidget()
        self.tree.setHeaderLabels(["field", "value"])
        self.tree.setColumnWidth(0, 170)
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(2, 2, 2, 2)
        lay.addWidget(self.tree)
        self._refresh_timer = QtCore.QTimer(self, singleShot=True, interval=300, timeout=self.refresh)
        self.set_session(session)

    def set_session(self, session: Session | None) -> None:
        if self.session is not None:
            for sig in self._signals(self.session):
                sig.disconnect(self._schedule)
        self.session = session
        self._refresh_timer.stop()
        if session is not None:
            for sig in self._signals(session):
                sig.connect(self._schedule)
        self.refresh()

    @staticmethod
    def _signals(s: Session):
        ev = s.events
        return (ev.frames_appended, ev.segment_labels_changed, ev.frame_labels_changed, ev.features_changed,
                ev.classes_changed, ev.scores_changed, ev.models_changed)

    def _schedule(self, *_) -> None:
        self._refresh_timer.start()

    def refresh(self) -> None:
        self.tree.clear()
        if self.session is None:
            return
        self._add(self.tree.invisibleRootItem(), self.session.summary())
        self.tree.expandToDepth(0)

    def _add(self, parent, obj) -> None:
        items = obj.items() if isinstance(obj, dict) else enumerate(obj)
        for k, v in items:
            it = QtWidgets.QTreeWidgetItem(parent, [str(k), "" if isinstance(v, (dict, list)) else _fmt(k, v)])
            if isinstance(v, (dict, list)):
                self._add(it, v)


def _fmt(k, v) -> str:
    if isinstance(v, float) and str(k) in ("fov_h", "aperture_v"):
        return f"{np.degrees(v):.1f}°"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


class FrameInfoPanel(QtWidgets.QWidget):
    """Time, pose and sonar settings of the current frame."""

    FIELDS = ("frame", "time", "pose (N, E, D)", "roll/pitch/yaw", "nav σ", "size", "range", "bearings", "sonar",
              "dtype", "ground truth")

    def __init__(self, session: Session | None = None, parent=None):
        super().__init__(parent)
        self.session: Session | None = None
        form = QtWidgets.QFormLayout(self)
        self.values: dict[str, QtWidgets.QLabel] = {}
        for f in self.FIELDS:
            lab = QtWidgets.QLabel("—")
            lab.setTextInteractionFlags(QtCore.Qt.TextSelectableByMouse)
            lab.setWordWrap(True)
            form.addRow(f, lab)
            self.values[f] = lab
        self.range_btn = QtWidgets.QPushButton("Set the true range…")
        self.range_btn.setToolTip("This session's fan images carried no range: 1 cm per pixel was assumed. "
                                  "Give the sonar's maximum range to make every distance real (undoable).")
        self.range_btn.clicked.connect(self.ask_range)
        self.range_btn.hide()
        form.addRow("", self.range_btn)
        self.set_session(session)

    def set_session(self, session: Session | None) -> None:
        if self.session is not None:
            self.session.events.current_frame.disconnect(self.show_frame)
            self.session.events.frames_appended.disconnect(self._refresh)
        self.session = session
        for lab in self.values.values():
            lab.setText("—")
        self.range_btn.hide()
        if session is not None:
            session.events.current_frame.connect(self.show_frame)
            session.events.frames_appended.connect(self._refresh)
            if len(session):
                self.show_frame(session.current_index)

    def _refresh(self, *_) -> None:
        if self.session is not None and len(self.session):
            self.show_frame(self.session.current_index)

    def ask_range(self) -> None:
        s = self.session
        if s is None or not len(s):
            return
        m, ok = QtWidgets.QInputDialog.getDouble(self, "True range", "Maximum range of the sonar (m)",
                                                 float(s.frames[0].ranges[-1]), 0.1, 1000.0, 2)
        if ok:
            s.set_max_range(m)

    def show_frame(self, i: int) -> None:
        s = self.session
        f = s.frames[i]
        t = s.frames.timestamps
        v = self.values
        v["frame"].setText(frame_label(i, len(s)))
        v["time"].setText(f"{utc(f.t_ns)}  (+{(t[i] - t[0]) * 1e-9:.3f} s)" if s.has_clock else
                          f"+{(t[i] - t[0]) * 1e-9:.3f} s (the source has no clock time: frame order only)")
        pose = s.pose_of_frame(i)
        if pose is not None:
            v["pose (N, E, D)"].setText(", ".join(f"{x:.2f}" for x in pose.xyz) + " m")
            v["roll/pitch/yaw"].setText(", ".join(f"{np.degrees(x):.1f}" for x in pose.rpy) + " °")
            v["nav σ"].setText("not recorded" if pose.cov is None else f"{np.sqrt(np.trace(pose.cov[:3, :3]) / 3):.3f} m")
        else:
            for k in ("pose (N, E, D)", "roll/pitch/yaw", "nav σ"):
                v[k].setText("no navigation in this session")
        v["size"].setText(f"{f.n_bins} bins × {f.n_beams} beams")
        assumed = s.range_assumed
        v["range"].setText(f"{f.ranges[0]:.2f} – {f.ranges[-1]:.2f} m" +
                           (" (assumed: 1 cm per pixel, the import gave no range)" if assumed else ""))
        v["range"].setStyleSheet("color: #e69f00" if assumed else "")
        self.range_btn.setVisible(assumed)
        d = np.diff(f.bearings)
        uni = "uniform" if d.size and np.allclose(d, d.mean(), rtol=1e-3) else "non-uniform"
        v["bearings"].setText(f"{np.degrees(f.bearings[0]):+.1f}° … {np.degrees(f.bearings[-1]):+.1f}° ({uni})")
        sp = f.spec

        def known(name, text):
            return text if sp.is_known(name) else "? "
        v["sonar"].setText(f"{sp.model}, {known('frequency_hz', f'{sp.frequency_hz / 1e3:.0f} ')}kHz, "
                           f"{np.degrees(sp.fov_h):.0f}° × {known('aperture_v', f'{np.degrees(sp.aperture_v):.0f}')}°, "
                           f"{known('frame_rate', f'{sp.frame_rate:g} ')}Hz"
                           + (" (? = unknown: the source did not say)" if sp.unknown else ""))
        v["dtype"].setText(str(f.intensity.dtype))
        gt = GroundTruth(s).frame(i, with_mask=False)
        known = gt is not None and gt["informative"] is not None
        v["ground truth"].setText("unknown" if not known else ("informative" if gt["informative"] else "not informative"))
