"""The reconstruction in the window: accepting annotated frames updates it by itself, off the GUI
thread; the 3D pane shows landmarks, ellipsoids, poses and elevation arcs (screenshot)."""

import pytest

pytest.importorskip("pytestqt")
from PySide6 import QtCore  # noqa: E402

from sonardesk.core.session import Session, SetFrameFeatures  # noqa: E402
from sonardesk.widgets.scene_3d import grab_with_3d  # noqa: E402


@pytest.fixture
def win(make_window, pool_x_copy):
    return make_window(pool_x_copy, with_3d=True)


def _four_frames(s):
    """The scripted operator and four frames spread over those that show 3+ of the target's features."""
    from sonardesk.core.proposal.scripted_operator import ScriptedOperator
    from sonardesk.core.session.ground_truth import GroundTruth
    gt = GroundTruth(s)
    ok = [i for i in range(len(s)) if sum(f["visible"] for f in gt.frame(i, with_mask=False)["features"]) >= 3]
    if len(ok) < 4:
        pytest.skip("the small pool-x fixture shows the target in too few frames")
    return ScriptedOperator(sigma_px=0.5, seed=4), ok[::max(len(ok) // 4, 1)][:4]


def test_accepted_frames_update_the_reconstruction_and_the_3d_pane(win, qtbot, artifacts):
    s = win.session
    op, pick = _four_frames(s)
    for f in pick[:-1]:
        s.commands.push(SetFrameFeatures(f, op.annotate(s, f)))
    last = pick[-1]
    win.annotator.start(last)
    win.annotator.points = [[r, th] for _, r, th in op.annotate(s, last)]
    assert win.annotator.accept()                       # the operator's Enter: the follower starts
    qtbot.waitUntil(lambda: "recon landmarks" in win.scene3d.layers, timeout=30000)
    assert "landmarks from 4 frames" in win.proposal_panel.recon_label.text()
    assert {"recon ellipsoids", "recon poses", "recon arcs"} <= set(win.scene3d.layers)
    assert len(s.reconstructions()) == 1
    win.docks["3D"].raise_()
    win.scene3d.camera_box.setCurrentText("top")
    qtbot.wait(300)
    win.scene3d.plotter.render()
    grab_with_3d(win).save(str(artifacts / "reconstruction_window.png"))
    img = win.scene3d.screenshot()
    assert img.std() > 5


def test_editing_clicks_reruns_and_runs_can_be_compared(win, qtbot):
    s = win.session
    op, pick = _four_frames(s)
    for f in pick:
        s.commands.push(SetFrameFeatures(f, op.annotate(s, f)))
    qtbot.waitUntil(lambda: len(s.reconstructions()) >= 1, timeout=30000)      # followed the clicks by itself
    n = len(s.reconstructions())
    s.commands.push(SetFrameFeatures(pick[0], []))                               # the operator deletes a frame's clicks
    qtbot.waitUntil(lambda: len(s.reconstructions()) == n + 1, timeout=30000)
    assert len(s.reconstructions()[-1][2]["frames"]) == 3
    win.act_undo.trigger()                                                       # and takes it back
    qtbot.waitUntil(lambda: len(s.reconstructions()) == n + 2, timeout=30000)
    assert len(s.reconstructions()[-1][2]["frames"]) == 4
    panel = win.recon_panel
    qtbot.waitUntil(lambda: panel.table.rowCount() == n + 2, timeout=5000)
    assert panel.table.item(0, 3).text().isdigit()
    panel.table.selectRow(0)                                                     # an older run back in the 3D pane
    assert "recon landmarks" in win.scene3d.layers


def test_hand_picked_frames_reconstruct_from_the_ticked_ones(win, qtbot, monkeypatch):
    from PySide6 import QtWidgets

    from sonardesk.widgets import recon_panel
    s = win.session
    op, pick = _four_frames(s)
    win.recon_panel.follow.setChecked(False)
    for f in pick:
        s.commands.push(SetFrameFeatures(f, op.annotate(s, f)))

    def exec_(dlg):
        assert dlg.list.count() == 4 and "clicks" in dlg.list.item(0).text()
        dlg.list.item(3).setCheckState(QtCore.Qt.Unchecked)
        return QtWidgets.QDialog.Accepted
    monkeypatch.setattr(recon_panel.FramePicker, "exec", exec_)
    win.recon_panel.pick_frames()
    qtbot.waitUntil(lambda: len(s.reconstructions()) == 1, timeout=30000)
    inputs = s.reconstructions()[-1][2]
    assert sorted(inputs["frames_requested"]) == sorted(pick[:3])
