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
        self.tree.setHeaderLabels(["", ""])
        self.tree.setHeaderHidden(True)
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
                ev.classes_changed, ev.scores_changed, ev.models_changed, ev.proposals_changed, ev.nav_changed)

    def _schedule(self, *_) -> None:
        self._refresh_timer.start()

    def refresh(self) -> None:
        self.tree.clear()
        if self.session is None:
            return
        root = self.tree.invisibleRootItem()
        for label, value, children in session_overview(self.session):
            it = QtWidgets.QTreeWidgetItem(root, [label, value])
            for cl, cv in children:
                QtWidgets.QTreeWidgetItem(it, [cl, cv])
        self.tree.expandAll()


def _duration(s: float) -> str:
    h, rem = divmod(int(round(s)), 3600)
    m, sec = divmod(rem, 60)
    return f"{h}:{m:02d}:{sec:02d}" if h else f"{m}:{sec:02d}"


def session_overview(s: Session) -> list[tuple[str, str, list[tuple[str, str]]]]:
    """What an operator wants to know of a session, in their words (not the store's field names)."""
    d = s.summary()
    sp = s.spec
    rows: list[tuple[str, str, list]] = [("Name", d["name"], []), ("File", d["path"], [])]
    t = s.frames.timestamps
    when = (utc(int(t[0]), ms=False) if s.has_clock else "no clock time (frame order only)") if t.size else "—"
    rows.append(("Recording", f"{d['frames']} frames, {_duration(d['duration_s'])}", [("starts", when)]))
    rng = f"{sp.min_range:.1f}–{sp.max_range:.1f} m" + (" (assumed)" if s.range_assumed else "")
    rows.append(("Sonar", sp.model, [("range", rng), ("beams × bins", f"{sp.n_beams} × {sp.n_bins}"),
                                    ("field of view", f"{np.degrees(sp.fov_h):.0f}°"),
                                    ("frequency", f"{sp.frequency_hz / 1e3:.0f} kHz" if sp.is_known("frequency_hz") else "unknown")]))
    nav = d["nav"]
    rows.append(("Navigation", f"{nav['samples']} poses over {_duration(nav['span_s'])}" if nav["samples"] else "none", []))
    labels = d["segment_labels"]
    rows.append(("Segment labels", f"{sum(labels.values())} in {len(labels)} classes" if labels else "none yet",
                 [(k, str(v)) for k, v in sorted(labels.items(), key=lambda kv: -kv[1])]))
    fl = d["frame_labels"]
    rows.append(("Frame labels", f"{fl['informative']} informative, {fl['not_informative']} not", []))
    rows.append(("Features", f"{d['features']} clicks on {d['annotated_frames']} frames", []))
    nets = [(w.label, f"{s.scored_count(w)} frames") for w in s.score_models()]
    rows.append(("Informative scores", f"{d['scored_frames']} scores" if nets else "not scored", nets))
    rows.append(("Proposals", str(d["proposals"]), []))
    rows.append(("Ground truth", f"{d['ground_truth_frames']} frames" if d["ground_truth_frames"] else "none", []))
    src = [(x["kind"], x["uri"]) for x in d["sources"]]
    imp = s.store.get_json("import") or {}
    if imp.get("source"):
        src.insert(0, ("imported from", str(imp["source"])))
    if src:
        rows.append(("Source", "", src))
    rows.append(("Schema", f"version {d['schema_version']}", []))
    return rows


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
        """Frames were appended (a live recording, an import): only the count changes for the frame shown."""
        s = self.session
        if s is not None and len(s):
            if getattr(self, "_shown_n", None) not in (None, len(s)) and self.values["frame"].text() != "—":
                self.values["frame"].setText(frame_label(s.current_index, len(s)))     # only more frames
            else:
                self.show_frame(s.current_index)             # the same frames, changed (a range set, a reload)
            self._shown_n = len(s)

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
        self._shown_n = len(s)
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
