"""`sonardesk gui`: the application, its window, and what it opens first (a session, a live dive, the demo)."""

from __future__ import annotations

import sys

from PySide6 import QtWidgets

from sonardesk.core.session import Session

from . import settings as st
from .main_window import MainWindow


def run_app(path: str | None, connect: str | None = None, record: str | None = None) -> int:
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv)
    app.setOrganizationName(st.ORG)
    app.setApplicationName(st.APP)
    win = MainWindow()
    win.show()
    app.aboutToQuit.connect(win.live.stop)      # the recording ends cleanly however the app quits
    if connect:            # a live dive from the start (`make live-demo`)
        import time
        win.live.start(record or f"dive-{time.strftime('%Y%m%d-%H%M%S')}.sonardesk", connect)
    elif path:
        win.open_path(path)
    else:
        from .demo import demo_path, ensure_demo
        if demo_path().exists():
            win.open_path(str(demo_path()))
        else:
            win.run_job("Generating the demo dive (first run only)…", lambda progress: Session.open(ensure_demo(progress)),
                        win.set_session)
    return app.exec()
