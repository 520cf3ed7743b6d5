"""The window under Xvfb: both directions of binding, 3D pane, undo/redo, settings, errors, screenshots."""

import numpy as np
import pytest

pytest.importorskip("pytestqt")
from PySide6 import QtCore, QtWidgets  # noqa: E402

from sonardesk.core.session import Session, SetFrameInformative  # noqa: E402
from sonardesk.widgets.scene_3d import grab_with_3d  # noqa: E402


@pytest.fixture
def qsettings(tmp_path):
    """Settings in a temporary ini file (as labelme's tests do), never the user's."""
    return QtCore.QSettings(str(tmp_path / "settings.ini"), QtCore.QSettings.IniFormat)


@pytest.fixture
def window(qtbot, qsettings, pool_x_copy):
    from sonardesk.app.main_window import MainWindow
    w = MainWindow(qsettings)
    qtbot.addWidget(w)
    w.show()
    qtbot.waitExposed(w)
    w.set_session(Session.open(pool_x_copy))
    yield w
    w.close()


def test_model_change_updates_views(window, qtbot):
    s = window.session
    s.current_index = 17
    assert window.timeline.slider.value() == 17
    assert "frame 18/40" in window.timeline.time_label.text()
    assert window.sonar_view.frame.index == 17
    assert window.panels["Frame"].values["frame"].text() == "18 of 40"
    img = window.sonar_view.image.image
    assert img is not None and img.max() > 0


def test_user_actions_change_the_model(window, qtbot):
    s = window.session
    s.current_index = 5
    qtbot.mouseClick(window.timeline.fwd_btn, QtCore.Qt.LeftButton)
    assert s.current_index == 6
    qtbot.mouseClick(window.timeline.back_btn, QtCore.Qt.LeftButton)
    assert s.current_index == 5
    window.timeline.slider.setValue(30)
    qtbot.waitUntil(lambda: s.current_index == 30, timeout=2000)
    window.timeline.jump_box.setValue(1.0)   # 1 s at 20 Hz
    qtbot.waitUntil(lambda: s.current_index == 20, timeout=2000)
    window.activateWindow()
    window.sonar_view.glw.setFocus()
    qtbot.waitUntil(lambda: QtWidgets.QApplication.activeWindow() is window, timeout=2000)
    qtbot.keyClick(window.sonar_view.glw, QtCore.Qt.Key_Right)
    assert s.current_index == 21
    qtbot.keyClick(window.sonar_view.glw, QtCore.Qt.Key_Left, QtCore.Qt.ShiftModifier)
    assert s.current_index == 11


def test_playback_advances_at_real_time(window, qtbot):
    s = window.session
    s.current_index = 0
    window.timeline.play()
    qtbot.wait(600)
    window.timeline.pause()
    assert 5 <= s.current_index <= 16   # ~12 frames at 20 Hz in 0.6 s, allowing for a busy machine


def test_polar_mode_and_hover_readout(window):
    v = window.sonar_view
    v.set_polar_mode(True)
    f = v.frame
    assert v.image.image.shape == f.intensity.shape
    x, y = v.to_view(f.ranges[60], f.bearings[10])
    r, th = v.from_view(x, y)
    assert r == pytest.approx(f.ranges[60]) and th == pytest.approx(f.bearings[10], abs=1e-6)
    v.set_polar_mode(False)
    text = v.describe(float(f.ranges[60]), float(f.bearings[10]))
    assert "bin 60 beam 10" in text and "world N" in text
    assert v.describe(0.01, 0.0) == "outside the fan"


def test_display_never_remaps_more_than_shown(window, qtbot):
    v = window.sonar_view
    window.resize(800, 600)
    qtbot.wait(300)
    v._refit_budget()
    g = v.geometry
    assert g.width * g.height <= max(v.shown_pixels(), 20_000) * 1.25


def test_undo_redo_through_the_menu(window, qtbot):
    s = window.session
    assert not window.act_undo.isEnabled()
    s.commands.push(SetFrameInformative(3, True))
    assert window.act_undo.isEnabled() and "label frame" in window.act_undo.text()
    window.act_undo.trigger()
    assert s.frame_labels() == {}
    assert window.act_redo.isEnabled()
    window.act_redo.trigger()
    assert s.frame_labels() == {3: True}
    assert 3 in window.timeline.marks.marks["labelled"]


def test_3d_pane_renders(window, qtbot, artifacts):
    sc = window.scene3d
    window.session.current_index = 10
    qtbot.wait(100)
    img = sc.screenshot()
    assert img.ndim == 3 and img.shape[0] > 50
    assert img.reshape(-1, img.shape[2]).std(0).max() > 5   # not blank
    assert {"trajectory", "seabed"} <= set(sc.layers) and any(k.startswith("object") for k in sc.layers)
    poly = sc.fan_polygon()
    assert poly.shape == (26, 3)
    for cam in sc.CAMERAS:
        sc.camera_box.setCurrentText(cam)
        qtbot.wait(50)


def test_the_3d_pane_takes_a_bounded_share_of_the_gui_thread_while_a_dive_streams_in(window, qtbot, monkeypatch):
    """While a dive is recorded the pane follows the vehicle and the growing track, but a render that
    costs 30 ms (software OpenGL) is spaced so that the pane takes at most RENDER_SHARE of the GUI
    thread: 2 s of 20 Hz pings and navigation used to render 125 times (each add_mesh rendered
    too), now at most a dozen."""
    import time
    from sonardesk.widgets.scene_3d import RENDER_SHARE
    sc, s = window.scene3d, window.session
    qtbot.wait(200)
    renders, tracks = [], []
    monkeypatch.setattr(sc.plotter, "render", lambda: (time.sleep(0.03), renders.append(time.perf_counter())))
    draw_track = sc._draw_track
    monkeypatch.setattr(sc, "_draw_track", lambda: (tracks.append(1), draw_track()))
    s.recording = True
    try:
        t0 = time.perf_counter()
        for k in range(40):
            s.current_index = 20 + k
            s.events.nav_changed.emit()
            qtbot.wait(50)
        busy = 0.03 * len(renders) / (time.perf_counter() - t0)
    finally:
        s.recording = False
    assert 2 <= len(renders) <= 14 and tracks, (len(renders), len(tracks))
    assert busy <= RENDER_SHARE + 0.1, busy
    assert sc._cost_s >= 0.025                        # the pane has learnt what a render costs


def test_the_3d_pane_is_a_native_window_that_drops_multisampling_on_software_opengl(window, qtbot):
    """One QOpenGLWidget anywhere in the window makes Qt compose the whole window through OpenGL at
    every repaint: with the sonar view at 20 Hz that took a third of a core on llvmpipe with the pane
    never rendering. The pane is a native window instead, which grab_with_3d puts in pictures. Under
    Xvfb OpenGL is Mesa's llvmpipe, where the pane renders without multisampling."""
    from PySide6.QtOpenGLWidgets import QOpenGLWidget
    assert not window.findChildren(QOpenGLWidget)
    sc = window.scene3d
    sc.request_render()
    qtbot.waitUntil(lambda: sc.software_gl is not None, timeout=5000)
    assert sc.software_gl is True and sc.plotter.ren_win.GetMultiSamples() == 0
    view = sc.plotter.interactor
    at = view.mapTo(window, QtCore.QPoint(0, 0))
    img = grab_with_3d(window).toImage().copy(QtCore.QRect(at, view.size()))
    shot = sc.screenshot()
    ptr = img.convertToFormat(img.Format.Format_RGB888)
    arr = np.frombuffer(ptr.constBits(), np.uint8).reshape(ptr.height(), ptr.bytesPerLine())[:, :3 * ptr.width()]
    assert shot.std() > 5 and abs(float(arr.mean()) - float(shot[..., :3].mean())) < 3   # the render, in place


def test_settings_persist(qtbot, qsettings, pool_x_copy):
    from sonardesk.app.main_window import MainWindow
    w = MainWindow(qsettings, with_3d=False)
    qtbot.addWidget(w)
    w.show()
    w.resize(1111, 777)
    w.docks["Frame"].hide()
    w.set_session(Session.open(pool_x_copy))
    w.close()
    w2 = MainWindow(qsettings, with_3d=False)
    qtbot.addWidget(w2)
    w2.show()
    assert w2.size() == QtCore.QSize(1111, 777)
    assert not w2.docks["Frame"].isVisible()
    assert str(pool_x_copy) in [a.text() for a in w2.recent_menu.actions()]
    w2.close()


def test_unreadable_file_shows_an_error_dialog(window, qtbot, tmp_path):
    bad = tmp_path / "broken.sonardesk"
    bad.write_bytes(b"\x00garbage" * 100)
    before = window.session
    window.open_path(str(bad))
    qtbot.waitUntil(lambda: getattr(window, "_last_error", None) is not None and window._last_error.isVisible(),
                    timeout=5000)
    text = window._last_error.text()
    assert str(bad) in text and "not a SonarDesk session" in text and "Traceback" not in text
    assert window.session is before   # the open session is untouched
    window._last_error.close()


def test_help_overlay(window, qtbot):
    window.help.toggle()
    assert window.help.isVisible()
    qtbot.keyClick(window.help, QtCore.Qt.Key_Escape)
    assert not window.help.isVisible()


def test_new_simulated_session_runs_in_a_worker(window, qtbot, tmp_path):
    from sonardesk.core.sim import simulate
    out = tmp_path / "new.sonardesk"
    done = []
    w = window.run_job("sim", lambda progress: simulate("pool-x", out, frames=6, beams=32, bins=64, progress=progress),
                       lambda s: (window.set_session(s), done.append(1)))
    qtbot.waitUntil(lambda: bool(done), timeout=30000)
    assert len(window.session) == 6


def test_cancel_leaves_nothing_behind(window, qtbot, tmp_path):
    from sonardesk.core.sim import simulate
    out = tmp_path / "cancelled.sonardesk"
    w = window.run_job("sim", lambda progress: simulate("pool-x", out, frames=400, beams=32, bins=64, batch=2,
                                                        progress=progress))
    w.cancel()
    qtbot.waitUntil(lambda: w.isFinished(), timeout=30000)
    assert w.was_cancelled and w.error is None       # cancelled is its own ending, not an error
    assert not out.exists() and not (tmp_path / "cancelled.sonardesk.partial").exists()
    if getattr(window, "_last_error", None):
        window._last_error.close()


def test_screenshot_of_the_main_window(window, qtbot, artifacts):
    window.resize(1600, 1000)
    window.session.current_index = 12
    window.scene3d.camera_box.setCurrentText("follow vehicle")
    qtbot.wait(400)
    window.scene3d.plotter.render()
    pix = grab_with_3d(window)
    path = artifacts / "main_window.png"
    assert pix.save(str(path))
    window.sonar_view.set_polar_mode(True)
    qtbot.wait(100)
    assert grab_with_3d(window).save(str(artifacts / "main_window_polar.png"))
    img = pix.toImage()
    assert img.width() >= 1500
