"""Screenshots of the Pilot, Labelling and Review layouts on simulated marina and bay-cinder dives
(docs/layout_*.png). Run under Xvfb: xvfb-run -a -s "-screen 0 1920x1080x24" .venv/bin/python tools/layout_screenshots.py"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("QT_API", "pyside6")
import torch  # noqa: E402,F401  (torch before Qt)
from PySide6 import QtCore, QtWidgets  # noqa: E402

from sonardesk.app.main_window import MainWindow  # noqa: E402
from sonardesk.core.session import Session  # noqa: E402
from sonardesk.core.sim import simulate  # noqa: E402
from sonardesk.widgets.scene_3d import grab_with_3d  # noqa: E402

OUT = Path(__file__).resolve().parent.parent / "docs"


def main() -> int:
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv)
    tmp = Path(tempfile.mkdtemp())
    for scenario, frames in (("marina", 60), ("bay-cinder", 120)):
        path = tmp / f"{scenario}.sonardesk"
        simulate(scenario, path, seed=5, frames=frames, beams=128, bins=256).close()
        win = MainWindow(QtCore.QSettings(str(tmp / f"{scenario}.ini"), QtCore.QSettings.IniFormat))
        win.setGeometry(0, 0, 1920, 1080)
        win.show()
        win.set_session(Session.open(path))
        win.session.current_index = frames // 2
        for name in ("pilot", "labelling", "review"):
            win.set_layout(name)
            t = QtCore.QElapsedTimer()
            t.start()
            while t.elapsed() < 2500:
                app.processEvents()
            if win.scene3d is not None:
                win.scene3d.plotter.render()
            out = OUT / f"layout_{name}_{scenario}.png"
            grab_with_3d(win).save(str(out))
            print(out)
        win.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
