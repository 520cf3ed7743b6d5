"""The window's longer actions, kept out of main_window.py (which composes): file actions (save a copy,
salvage, About) and the informative-frame network (score the session, train a network). Mixed into
MainWindow; each uses only the window's session, run_job and status bar."""

from __future__ import annotations

import os

from PySide6 import QtWidgets

from sonardesk.core.errors import InputError
from sonardesk.core.session import Session


class FileActions:
    def salvage(self, path: str, out: str | None = None) -> None:
        """Recover what is readable of a damaged session into a new file, then open that."""
        if out is None:
            stem = os.path.splitext(path)[0]
            out, _ = QtWidgets.QFileDialog.getSaveFileName(self, "Save the salvaged session as", f"{stem}-salvaged.sonardesk",
                                                           "SonarDesk session (*.sonardesk)")
            if not out:
                return
        from sonardesk.core.session.salvage import salvage

        def done(r):
            self.open_path(r["to"])
            notes = "".join(f"; {n}" for n in r["tables"].get("settings", {}).get("notes", []))
            self.statusBar().showMessage(f"salvaged into {r['to']}: {r['lost_rows']} unreadable row(s) left behind{notes}")
        self.run_job(f"Salvaging {os.path.basename(path)}…", lambda progress: salvage(path, out, progress), done)

    def save_copy_dialog(self) -> None:
        if self.session is None:
            return self.show_error("open a session first")
        p, _ = QtWidgets.QFileDialog.getSaveFileName(self, "Save a copy of the session",
                                                     str(self.session.path.with_name(self.session.path.stem + "-copy.sonardesk")),
                                                     "SonarDesk session (*.sonardesk)")
        if p:
            self.save_copy(p)

    def save_copy(self, dest: str) -> None:
        """A complete copy while the session stays open (SQLite's backup API), off the GUI thread."""
        s = self.session
        self.run_job(f"Saving a copy to {os.path.basename(dest)}…", lambda progress: s.save_copy(dest),
                     lambda p: self.statusBar().showMessage(f"copy saved to {p}"))

    def about(self) -> None:
        from sonardesk.core import __version__
        QtWidgets.QMessageBox.about(self, "About SonarDesk", (
            f"<b>SonarDesk {__version__}</b><br>A workstation for underwater imaging sonar: live view, "
            "labelling, segment classification and 3D reconstruction.<br><br>Methods: informative-frame "
            "proposal and acoustic structure from motion; segment classification for semantic maps; CAD "
            "structures as semantic landmarks (see the README for the papers).<br><br>"
            "Built on PySide6, pyqtgraph, PyVista/VTK, PyTorch, scikit-learn, OpenCV, GTSAM and rosbags. "
            "BSD-3-Clause."))

    def save_layout(self) -> None:
        self.settings.setValue("MainWindow/geometry", self.saveGeometry())
        self.settings.setValue("MainWindow/state", self.saveState())
        if self.layout_name:
            self.settings.setValue(f"Layouts/{self.layout_name}", self.saveState())
        self.settings.sync()


class InformativeActions:
    def campaign_dialog(self, folder: str | None = None):
        """The sessions of a folder (a campaign) with their state; double-click opens one."""
        if folder is None:
            folder = QtWidgets.QFileDialog.getExistingDirectory(self, "A campaign folder (its *.sonardesk)")
            if not folder:
                return None
        from sonardesk.widgets.campaign_view import CampaignView
        dlg = CampaignView(folder, self)
        dlg.open_requested.connect(self.open_path)
        dlg.show()
        return dlg

    def score_session(self) -> None:
        if self.session is None:
            return self.show_error("open a session first")
        path = str(self.session.path)
        from sonardesk.core.informative import weights
        choice = weights.chosen(self.session)

        def job(progress):
            with Session.open(path, check=False) as s:
                sc = weights.scorer(s, choice)
                sc.score_session(s, progress=progress)
                return sc.weights
        self.run_job(f"Scoring frames with {choice.label}…", job, self._scored_elsewhere,
                     on_cancel=lambda msg: self._scored_elsewhere(choice.id, msg))

    def _scored_elsewhere(self, wid, message: str | None = None) -> None:
        """A worker wrote scores through its own connection: tell this window's views."""
        if self.session is not None:
            self.session.events.scores_changed.emit(wid.key)
        self.statusBar().showMessage(message or f"scored with {wid.label}")

    def train_network(self) -> None:
        """Retrain the informative-frame network on this session's labels (operator labels win over
        ground truth), calibrated and given a suggested T_info on the latest fifth of the labelled frames
        (core/informative/fit.py); the weights are kept in the session and used for scoring it."""
        if self.session is None:
            return self.show_error("open a session first")
        path = str(self.session.path)

        def job(progress):
            import numpy as np
            from sonardesk.core.informative import weights
            from sonardesk.core.informative.data import prepare_many
            from sonardesk.core.informative.fit import fit_frame_scorer
            from sonardesk.core.session.ground_truth import GroundTruth
            with Session.open(path, check=False) as s:
                y = GroundTruth(s).informative().astype(int) if GroundTruth(s) else np.full(len(s), -1)
                for f, v in s.frame_labels().items():
                    y[f] = int(v)
                keep = np.flatnonzero(y >= 0)
                if keep.size < 10 or len(set(y[keep])) < 2:
                    raise InputError(f"{path}: label at least 10 frames, informative and not, before training")
                f = fit_frame_scorer(prepare_many(s.frames[int(i)] for i in keep), y[keep], keep, epochs=10,
                                     progress=progress)
                choice = weights.store_trained(s, f.model, "atrous", {}, {"frames": int(keep.size), **f.meta()})
                weights.scorer(s, choice).score_session(s)
            return choice
        self.run_job("Training the informative-frame network…", job, lambda c: (
            self.session.events.models_changed.emit(), self._scored_elsewhere(
                c.id, f"trained {c.label}: stored in the session, chosen for scoring")))

