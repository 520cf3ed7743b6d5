"""Field mapping in the window: Build field map runs in a worker, the Mapping panel lists swaths and
structures, the 3D pane shows the cloud, swaths, seabed and the fitted CAD mesh over its points
(screenshot), the before/after-registration toggle, a model added from a file, results after reopening."""

import numpy as np
import pytest

pytest.importorskip("pytestqt")
import pyvista as pv  # noqa: E402
from PySide6 import QtCore  # noqa: E402

from sonardesk.widgets.scene_3d import grab_with_3d  # noqa: E402


@pytest.fixture
def win(make_window, oilfield_mini_copy):
    return make_window(oilfield_mini_copy, with_3d=True)


def _build(win, qtbot):
    p = win.mapping_panel
    p.delta.setValue(0.08)
    assert p.build.isEnabled()
    qtbot.mouseClick(p.build, QtCore.Qt.LeftButton)
    qtbot.waitUntil(lambda: len(win.session.field_maps()) == 1, timeout=90000)
    qtbot.waitUntil(lambda: "field model 0" in win.scene3d.layers, timeout=20000)


def test_build_shows_the_field_and_the_fitted_manifold(win, qtbot, artifacts):
    _build(win, qtbot)
    p = win.mapping_panel
    assert p.swaths.rowCount() == 3 and p.swaths.item(0, 7).text() == "anchor"
    rows = {p.fits.item(r, 0).text(): p.fits.item(r, 1).text() for r in range(p.fits.rowCount())}
    assert rows == {"wellhead": "not found", "template": "not found", "riser-base": "not found", "manifold": "found"}
    assert "world model" in p.info.text() and "×" in p.info.text()
    layers = set(win.scene3d.layers)
    assert {"field cloud", "field seabed", "field fit points 0", "field swath 0", "field swath 2"} <= layers
    win.scene3d.camera_box.setCurrentText("free")
    pl = win.scene3d.plotter
    T = np.asarray(win.session.field_maps()[0].result["fits"][0]["matrix"])
    c = np.array([T[1, 3], T[0, 3], -T[2, 3]])                     # the manifold, in display axes
    pl.camera_position = [tuple(c + [-5, -6, 6]), tuple(c), (0, 0, 1)]
    from sonardesk.app import layouts
    layouts.switch(win, "review")
    win.docks["Mapping"].raise_()
    qtbot.wait(200)
    img = win.scene3d.screenshot()
    from PIL import Image
    Image.fromarray(img).save(artifacts / "mapping_3d.png")
    grab_with_3d(win).save(str(artifacts / "mapping_window.png"))
    assert img.std() > 10                                          # something drawn, not a flat background
    before = np.asarray(pv.wrap(win.scene3d.layers["field cloud"].GetMapper().GetInput()).points)
    p.before.setChecked(True)
    after_toggle = np.asarray(pv.wrap(win.scene3d.layers["field cloud"].GetMapper().GetInput()).points)
    assert np.abs(after_toggle - before).max() > 0.02             # the swath shifts taken back off


def test_results_reopen_and_models_can_be_added(win, qtbot, oilfield_mini_copy, make_window, tmp_path):
    _build(win, qtbot)
    import pyvista as pv
    pv.Cylinder(radius=0.4, height=2.0, direction=(0, 0, 1)).triangulate().save(tmp_path / "buoy.stl", binary=False)
    win.mapping.add_model(str(tmp_path / "buoy.stl"))
    names = [win.mapping_panel.catalogue.item(i).data(QtCore.Qt.UserRole)
             for i in range(win.mapping_panel.catalogue.count())]
    assert "buoy" in names
    (tmp_path / "junk.obj").write_text("not a mesh at all")
    win.mapping.add_model(str(tmp_path / "junk.obj"))
    box = win.findChild(type(win), "errorDialog") or next(
        (w for w in win.findChildren(QtCore.QObject) if w.objectName() == "errorDialog"), None)
    assert box is not None and "junk.obj" in box.text()
    box.close()
    win.set_session(None)
    w2 = make_window(oilfield_mini_copy, with_3d=True)
    qtbot.waitUntil(lambda: "field model 0" in w2.scene3d.layers, timeout=20000)
    p2 = w2.mapping_panel
    assert p2.runs.count() == 1 and p2.fits.rowCount() == 4
    assert "buoy" in [p2.catalogue.item(i).data(QtCore.Qt.UserRole) for i in range(p2.catalogue.count())]
