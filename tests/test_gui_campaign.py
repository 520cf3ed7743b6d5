"""File > Campaign: the sessions of a folder with their state, a corrupt one named, double-click opens."""

import shutil

import pytest

pytest.importorskip("pytestqt")


def test_campaign_view_lists_and_opens(make_window, sim_pool_x, pool_x_copy, tmp_path, qtbot, artifacts):
    folder = tmp_path / "campaign"
    folder.mkdir()
    for k in range(3):
        shutil.copy(sim_pool_x, folder / f"dive{k}.sonardesk")
    (folder / "broken.sonardesk").write_text("junk")
    from sonardesk.core.batch import run
    run("scores", [str(folder / "dive1.sonardesk")], None, chunk=20)
    win = make_window(pool_x_copy)                # a window may write (segments): never the shared dive
    dlg = win.campaign_dialog(str(folder))
    qtbot.waitUntil(lambda: dlg.table.rowCount() == 4, timeout=20000)
    rows = {dlg.table.item(r, 0).text(): r for r in range(4)}
    assert dlg.table.item(rows["dive1.sonardesk"], 3).text() == "40"          # scored frames
    assert dlg.table.item(rows["dive0.sonardesk"], 3).text() == "0"
    assert "broken.sonardesk" in dlg.table.item(rows["broken.sonardesk"], 6).text()
    assert "1 cannot be read" in dlg.info.text()
    dlg.grab().save(str(artifacts / "campaign_view.png"))
    dlg._open(rows["dive2.sonardesk"], 0)
    qtbot.waitUntil(lambda: win.session is not None and win.session.path.name == "dive2.sonardesk", timeout=20000)
