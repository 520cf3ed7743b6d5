"""Export a frame range of the sonar view, with its overlays and HUD, to an MP4 (OpenCV's VideoWriter,
MPEG-4 Part 2 'mp4v', which every OpenCV wheel can write). Runs on the GUI thread frame by frame (the view
must paint each one), with a progress dialog that cancels; a cancelled export removes its partial file."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets


def grab_bgr(widget: QtWidgets.QWidget, size: tuple[int, int] | None = None) -> np.ndarray:
    img = widget.grab().toImage().convertToFormat(QtGui.QImage.Format_RGB888)
    if size is not None and (img.width(), img.height()) != size:
        img = img.scaled(size[0], size[1], QtCore.Qt.IgnoreAspectRatio, QtCore.Qt.SmoothTransformation)
    w, h, bpl = img.width(), img.height(), img.bytesPerLine()
    a = np.frombuffer(img.constBits(), np.uint8, count=bpl * h).reshape(h, bpl)[:, : w * 3].reshape(h, w, 3)
    return cv2.cvtColor(a, cv2.COLOR_RGB2BGR)


def export_video(window, path: str, first: int, last: int, fps: float | None = None, progress=None) -> dict:
    """Frames first..last (0-based, inclusive) of the window's session as shown in the sonar view."""
    s = window.session
    if s is None or not len(s):
        raise ValueError("no session to export")
    first, last = max(0, first), min(len(s) - 1, last)
    if last < first:
        raise ValueError(f"frames {first + 1}-{last + 1}: an empty range")
    p = Path(path)
    if p.suffix.lower() != ".mp4":
        raise ValueError(f"{p}: video exports are .mp4")
    fps = float(fps or s.spec.frame_rate or 10.0)
    view = window.sonar_view
    was = s.current_index
    s.current_index = first
    QtWidgets.QApplication.processEvents()
    h, w = grab_bgr(view).shape[:2]
    size = (w - w % 2, h - h % 2)                      # even sizes: what MPEG-4 encoders accept
    tmp = p.with_name(p.name + ".partial.mp4")
    vw = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"mp4v"), fps, size)
    if not vw.isOpened():
        raise OSError(f"{p}: OpenCV cannot write MPEG-4 here")
    n = 0
    try:
        for i in range(first, last + 1):
            s.current_index = i
            QtWidgets.QApplication.processEvents()
            vw.write(grab_bgr(view, size))
            n += 1
            if progress is not None and progress(n, last - first + 1) is False:
                vw.release()
                tmp.unlink(missing_ok=True)
                return {"file": None, "frames": n, "cancelled": True}
        vw.release()
        os.replace(tmp, p)
    except BaseException:
        vw.release()
        tmp.unlink(missing_ok=True)
        raise
    finally:
        s.current_index = was
    return {"file": str(p), "frames": n, "fps": fps, "size": list(size)}


def export_dialog(window) -> None:
    s = window.session
    if s is None or not len(s):
        return
    first, ok = QtWidgets.QInputDialog.getInt(window, "Export video", "First frame", s.current_index + 1, 1, len(s))
    if not ok:
        return
    last, ok = QtWidgets.QInputDialog.getInt(window, "Export video", "Last frame", min(len(s), first + 199), first, len(s))
    if not ok:
        return
    path, _ = QtWidgets.QFileDialog.getSaveFileName(window, "Export video", str(s.path.with_suffix(".mp4")), "MP4 (*.mp4)")
    if not path:
        return
    dlg = QtWidgets.QProgressDialog("Writing the video…", "Cancel", 0, last - first + 1, window)
    dlg.setWindowModality(QtCore.Qt.WindowModal)

    def progress(done, total):
        dlg.setValue(done)
        return not dlg.wasCanceled()
    try:
        rep = export_video(window, path, first - 1, last - 1, progress=progress)
    except (ValueError, OSError) as e:
        window.show_error(e)
        return
    finally:
        dlg.close()
    window.statusBar().showMessage("video export cancelled: nothing written" if rep.get("cancelled")
                                   else f"{rep['frames']} frames written to {rep['file']}", 10000)
