"""File > Export training set… / Import labels…: the COCO and ARACATI CSV training sets from the window
(the same core calls as `sonardesk labels export|import`), run off the GUI thread."""

from __future__ import annotations

from PySide6 import QtWidgets

from sonardesk.core.session import Session


def export_training_set(win, out: str | None = None, fmt: str | None = None) -> None:
    s = win.session
    if s is None:
        return win.show_error("open a session first")
    if fmt is None:
        fmt, ok = QtWidgets.QInputDialog.getItem(win, "Export training set", "Format",
                                                 ["coco (fan images, masks, sonar metadata)",
                                                  "csv (ARACATI 2014 segment tables)"], 0, False)
        if not ok:
            return
        fmt = fmt.split()[0]
    if out is None:
        out = QtWidgets.QFileDialog.getExistingDirectory(win, "Folder for the training set", str(s.path.parent))
        if not out:
            return
    path = str(s.path)

    def job(progress):
        from sonardesk.core.io.training_sets import export_aracati_csv, export_coco
        with Session.open(path, check=False) as own:
            return export_coco(own, out, progress=progress) if fmt == "coco" else export_aracati_csv(own, out)
    win.run_job(f"Exporting the training set ({fmt})…", job, lambda r: win.statusBar().showMessage(
        f"training set written to {r['out']}: " + ", ".join(f"{v} {k}" for k, v in r.items()
                                                            if isinstance(v, int))))


def import_labels(win, source: str | None = None) -> None:
    s = win.session
    if s is None:
        return win.show_error("open a session first")
    if source is None:
        source = QtWidgets.QFileDialog.getExistingDirectory(
            win, "Training set folder (annotations.json, or *_gd.csv and *_svm.csv)", str(s.path.parent))
        if not source:
            return
    from sonardesk.core.io.training_import import import_training_set
    try:
        r = import_training_set(s, source)        # one transaction; quick (labels and masks, no pixels re-read)
    except Exception as e:                        # noqa: BLE001  (one line for bad files, details for bugs)
        return win.show_error(e)
    skipped = len(r.get("skipped_frames", []))
    win.statusBar().showMessage(f"imported {r['labels']} labels ({r['format']})"
                                + (f"; {skipped} frames skipped (already labelled or not in this session)" if skipped else ""))
