"""The pilot's window during a live dive: a real vehicle on 127.0.0.1 publishes, the window records and
follows the newest ping, the pilot scrubs back and returns, drops marks, measures, and sees the HUD."""

from __future__ import annotations

import csv
import json
import threading

import numpy as np
from PySide6 import QtCore, QtWidgets

from sonardesk.core.live.priority import LivePriority
from sonardesk.core.live.vehicle import Vehicle
from sonardesk.core.session import Session, mounting_from_user

from test_live_link import free_port


def test_live_window_records_follows_marks_and_measures(qtbot, sim_pool_x, pool_x_copy, make_window, tmp_path, artifacts):
    ep = f"tcp/127.0.0.1:{free_port()}"
    v = Vehicle(sim_pool_x, ep, rate=20.0)
    t = threading.Thread(target=v.run, kwargs={"seconds": 60}, daemon=True)
    t.start()
    w = make_window(pool_x_copy)                  # a window may write (segments): never the shared dive
    w.resize(1500, 950)
    out = tmp_path / "dive.sonardesk"
    # File > Live work priority > Shared: on a loaded 2-core CI machine under software rendering no core is
    # ever idle, and background children get nothing (test_live_priority.py tests that, and the default)
    w.live_priority_actions[LivePriority.SHARED].trigger()
    try:
        w.live.start(str(out), ep, mounting=mounting_from_user((0.3, 0, 0.1), 20.0))
        s = w.session
        assert s.path == out and abs(s.mounting.rpy[1] + np.radians(20)) < 1e-9
        qtbot.waitUntil(lambda: len(s) >= 25, timeout=20000)
        qtbot.waitUntil(lambda: s.current_index >= len(s) - 3, timeout=3000)       # following the live head
        assert "● LIVE" in w.live.status.text() and "Hz" in w.live.status.text()
        # the live methods are consumers of the dive's one pipeline: every recorded ping, not every shown one
        w.proposal_panel.reset()                                          # Start queue: live scoring
        w.docks["Segments"].show()
        w.docks["Segments"].raise_()                                      # live segment naming
        pipe = w.live.dive.pipeline
        qtbot.waitUntil(lambda: {"display", "informative", "segments"} <= set(pipe.consumers), timeout=10000)
        n_attached = len(s)
        qtbot.waitUntil(lambda: pipe.stats()["informative"]["done"] >= 10, timeout=40000)   # the child starts first
        qtbot.waitUntil(lambda: pipe.stats()["segments"]["done"] >= 3, timeout=30000)
        st = pipe.stats()
        assert st["informative"]["priority"] == st["segments"]["priority"] == "shared"
        offered = st["informative"]["done"] + st["informative"]["dropped"] + 2           # + in flight, waiting
        assert offered >= len(s) - n_attached, (st, len(s), n_attached)                  # offered every ping since
        w.docks["Frame"].raise_()
        # the pilot scrubs back: the recording goes on, the view stays where the pilot is
        w.activateWindow()
        qtbot.waitUntil(lambda: QtWidgets.QApplication.activeWindow() is w, timeout=3000)
        for _ in range(5):
            qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_Left)
        held = s.current_index
        n = len(s)
        qtbot.waitUntil(lambda: len(s) >= n + 10, timeout=10000)
        assert s.current_index == held and not w.live.following
        qtbot.wait(600)
        assert "reviewing" in w.live.status.text()
        qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_End)
        assert w.live.following
        qtbot.waitUntil(lambda: s.current_index >= len(s) - 3, timeout=3000)
        # pause on a ping to work on it: a mark at the cursor, a measurement
        w.live.following = False
        f = s.current_frame()
        r, th = float(f.ranges[len(f.ranges) // 2]), float(f.bearings[len(f.bearings) // 2 + 5])
        w.sonar_view.hovered.emit(r, th)
        qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_M)
        marks = s.marks()
        assert len(marks) == 1 and marks[0].xyz is not None and marks[0].frame_idx == s.current_index
        pose = s.pose_of_frame(s.current_index)
        assert np.hypot(marks[0].xyz[0] - pose.xyz[0], marks[0].xyz[1] - pose.xyz[1]) < r + 0.5
        assert w.marks_panel.table.rowCount() == 1 and w.marks_overlay.shown == ["M1"]
        w.marks_panel.table.item(0, 0).setText("tyre")                 # renamed in place: an undoable command
        assert s.marks()[0].name == "tyre"
        qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_D)
        assert w.measure.active
        w.sonar_view.clicked.emit(float(f.ranges[20]), float(f.bearings[10]), QtCore.Qt.NoModifier)
        w.sonar_view.clicked.emit(float(f.ranges[100]), float(f.bearings[50]), QtCore.Qt.NoModifier)
        assert " m, bearing " in w.measure.text and w.measure.text.endswith("°")
        assert not s.segment_labels()                                   # the clicks measured, they labelled nothing
        w.marks_panel.measure_mode.setCurrentText("area")                # a polygon
        for b, k in ((10, 20), (50, 20), (50, 60), (10, 60)):
            w.sonar_view.clicked.emit(float(f.ranges[k]), float(f.bearings[b]), QtCore.Qt.NoModifier)
        assert w.measure.text.startswith("area ") and "(4 points)" in w.measure.text
        w.marks_panel.altitude.setValue(3.0)
        w.marks_panel.measure_mode.setCurrentText("shadow height")
        for k in (60, 90):
            w.sonar_view.clicked.emit(float(f.ranges[k]), float(f.bearings[30]), QtCore.Qt.NoModifier)
        assert w.measure.text.startswith("height ") and "altitude 3.0 m" in w.measure.text
        w.marks_panel.measure_mode.setCurrentText("distance")
        w.sonar_view.clicked.emit(float(f.ranges[20]), float(f.bearings[10]), QtCore.Qt.NoModifier)
        w.sonar_view.clicked.emit(float(f.ranges[100]), float(f.bearings[50]), QtCore.Qt.NoModifier)
        qtbot.wait(600)
        hud = w.hud.text()
        assert "HDG" in hud and "DEPTH" in hud and "LINK" in hud and "DROPS" in hud, hud
        w.docks["Link"].show()
        w.docks["Link"].raise_()
        qtbot.waitUntil(lambda: w.link_panel.topics.rowCount() == 2, timeout=3000)
        assert "● connected" in w.link_panel.head.text() and "zenoh" in w.link_panel.head.text()
        rows = {w.link_panel.topics.item(r, 0).text(): w.link_panel.topics.item(r, 2).text() for r in range(2)}
        assert rows == {"/sonar/image": "sonar", "/nav/odom": "navigation"}
        assert "consumer display" in w.link_panel.log.toPlainText()
        w.docks["Link"].grab().save(str(artifacts / "live_link_panel.png"))
        w.docks["Marks"].show()
        w.docks["Marks"].raise_()
        qtbot.waitUntil(lambda: "marks (1)" in [it.name() for it in w.panels["Map"].plot.getPlotItem().listDataItems()], timeout=3000)
        w.grab().save(str(artifacts / "live_window.png"))
        st = w.live.state()
        assert st["recording"]["dropped"] == 0 and st["skipped"] == 0 and st["latency_ms_p50"] is not None
        # exports
        w.marks_panel.export(str(tmp_path / "marks.csv"))
        w.marks_panel.export(str(tmp_path / "marks.geojson"))
        rows = list(csv.DictReader(open(tmp_path / "marks.csv")))
        assert rows[0]["name"] == "tyre" and abs(float(rows[0]["range_m"]) - r) < 1e-6
        gj = json.loads((tmp_path / "marks.geojson").read_text())
        assert gj["features"][0]["geometry"]["coordinates"][:2] == [marks[0].xyz[1], marks[0].xyz[0]]
        rec = w.live.stop()
        assert "recording ended" in w.live.status.text() and rec["recorded"] == len(s)
    finally:
        v.stop()
        t.join(timeout=3)
        v.close()
    with Session.open(out) as s2:                   # everything is in the file
        assert len(s2) >= 35 and s2.marks()[0].name == "tyre" and len(s2.nav) >= len(s2) - 1


def test_marks_appear_in_the_3d_pane_and_on_the_map(qtbot, pool_x_copy, make_window, artifacts):
    from sonardesk.core.session import AddMark
    w = make_window(pool_x_copy, with_3d=True)
    s = w.session
    f = s.frames[10]
    s.commands.push(AddMark(10, float(f.ranges[60]), 0.1, name="cone"))
    assert "marks" in w.scene3d.layers and "mark names" in w.scene3d.layers
    assert any(it.name() == "marks (1)" for it in w.panels["Map"].plot.getPlotItem().listDataItems())
    s.commands.undo()
    assert "marks" not in w.scene3d.layers


def test_a_frame_range_exports_to_mp4_with_the_overlays(qtbot, pool_x_copy, make_window, tmp_path):
    import cv2

    from sonardesk.app.video_export import export_video
    w = make_window(pool_x_copy)
    w.resize(1200, 800)
    out = tmp_path / "clip.mp4"
    rep = export_video(w, str(out), 5, 14)
    assert rep["frames"] == 10 and out.exists() and w.session.current_index == 0
    cap = cv2.VideoCapture(str(out))
    n, first = 0, None
    while True:
        ok, img = cap.read()
        if not ok:
            break
        first = img if first is None else first
        n += 1
    assert n == 10 and (first.shape[1], first.shape[0]) == tuple(rep["size"])
    assert first.std() > 5                                # a picture, not a blank frame
    import pytest
    with pytest.raises(ValueError):
        export_video(w, str(tmp_path / "clip.avi"), 0, 3)
    assert export_video(w, str(tmp_path / "c2.mp4"), 0, 9, progress=lambda d, t: d < 3)["cancelled"]
    assert not (tmp_path / "c2.mp4").exists()


def test_ping_filters_and_auto_gain_on_the_view(qtbot, pool_x_copy, make_window):
    from sonardesk.core.sonar.ping_filters import PingFilter
    w = make_window(pool_x_copy)
    v, s = w.sonar_view, w.session
    s.current_index = 12
    qtbot.wait(50)
    plain = v.image.image.copy()
    v.filter_box.setCurrentIndex(1)                            # average 4 pings
    assert v.ping_filter == PingFilter("average", 4)
    averaged = v.image.image.copy()
    assert averaged.shape == plain.shape and not np.array_equal(averaged, plain)
    expect = np.rint(np.mean([s.frames[i].intensity.astype(np.float32) for i in (9, 10, 11, 12)], axis=0))
    mine = PingFilter("average", 4).apply(PingFilter("average", 4).window(s.frames, 12))
    assert np.array_equal(mine, expect.astype(np.uint16))
    import cv2
    grain = lambda a: (a.astype(np.float32) - cv2.blur(a.astype(np.float32), (5, 5))).std()   # noqa: E731
    assert grain(mine) < 0.8 * grain(s.frames[12].intensity)  # speckle averaged down (8-bit log samples)
    v.filter_box.setCurrentIndex(2)                            # persistence: never darker than the ping itself
    pers = PingFilter("persistence", 8).apply(PingFilter("persistence", 8).window(s.frames, 12))
    assert np.all(pers >= s.frames[12].intensity)
    v.filter_box.setCurrentIndex(0)
    assert np.array_equal(v.image.image, plain)
    levels = v.mapper.levels
    v.gain_box.setChecked(True)
    s.current_index = 30
    qtbot.wait(50)
    assert v.auto_gain and v.mapper.levels != levels           # the gain followed the new ping


def test_north_up_turns_the_fan_and_everything_drawn_on_it(qtbot, pool_x_copy, make_window, artifacts):
    from PySide6 import QtCore as QC, QtGui as QG
    w = make_window(pool_x_copy)
    v, s = w.sonar_view, w.session
    s.current_index = 20
    qtbot.wait(50)
    v.north_box.setChecked(True)
    pose = s.pose_of_frame(20)
    psi = pose.rpy[2] + s.mounting.rpy[2]
    assert abs(v._psi - psi) < 1e-9 and v.plot.getAxis("left").labelText == "north"
    r, th = 6.0, 0.3
    x, y = v.to_view(r, th)
    az = psi + th                                             # the return's azimuth from north, clockwise
    assert abs(float(x) - r * np.sin(az)) < 1e-9 and abs(float(y) - r * np.cos(az)) < 1e-9
    rr, tt = v.from_view(x, y)
    assert abs(float(rr) - r) < 1e-9 and abs(float(tt) - th) < 1e-9
    g = v.geometry                                            # the image turned the same way as the overlays
    px = QG.QTransform(g.resolution, 0, 0, -g.resolution, g.y_min, g.x_max).inverted()[0].map(
        QC.QPointF(r * np.sin(th), r * np.cos(th)))
    q = v.image.transform().map(px)
    assert abs(q.x() - float(x)) < 1e-6 and abs(q.y() - float(y)) < 1e-6
    w.gt_overlay.set_visible(True)
    qtbot.wait(100)
    v.grab().save(str(artifacts / "north_up.png"))
    v.north_box.setChecked(False)
    x0, y0 = v.to_view(r, th)
    assert abs(float(x0) - r * np.sin(th)) < 1e-9 and v.plot.getAxis("left").labelText == "forward"
