"""The reconstruction follows the operator: whenever the clicks change (a proposed frame accepted, a click
set edited, undone or redone) it is recomputed off the GUI thread (its own connection to the session
file), stored, and the 3D pane redraws it; the Proposals and Reconstruction panels say how good it is.
Also the menu's and panel's runs on all annotated frames or the accepted proposals only."""

from __future__ import annotations

from PySide6 import QtCore

from sonardesk.core.errors import user_message
from sonardesk.core.session import Session

from sonardesk.widgets.background import BackgroundCall


def summary(rep: dict) -> str:
    sig = sorted(rep["sigma_m"].values())
    med = sig[len(sig) // 2] * 100 if sig else float("nan")
    txt = (f"reconstruction: {rep['landmarks']} landmarks from {len(rep['frames_used'])} frames, median sigma "
           f"{med:.1f} cm, solved in {rep['solve_ms']:.0f} ms")
    if rep.get("unconstrained"):
        txt += f"; {len(rep['unconstrained'])} unconstrained"
    t = rep.get("truth") or {}
    if "sse_cm2" in t:
        txt += f"; against the truth: SSE {t['sse_cm2']:.0f} cm² (shape {t.get('sse_shape_cm2', float('nan')):.1f} cm²)"
    if rep.get("frames_rejected"):
        txt += f"; {len(rep['frames_rejected'])} frame(s) left out"
    return txt


class ReconstructionFollower(QtCore.QObject):
    """Connect to the window: reconstructs when a proposed frame is accepted."""

    message = QtCore.Signal(str)

    def __init__(self, window):
        super().__init__(window)
        self.window = window
        self.call = BackgroundCall(self)
        self.last: dict | None = None
        self.session = None
        self._debounce = QtCore.QTimer(self, singleShot=True, interval=400, timeout=self._follow)

    def set_session(self, session) -> None:
        if self.session is not None:
            try:
                self.session.events.features_changed.disconnect(self._changed)
            except (TypeError, ValueError, RuntimeError):
                pass
        self.session = session
        self.call.cancel()
        if session is not None:
            session.events.features_changed.connect(self._changed)

    def _changed(self, _frame: int) -> None:
        self._debounce.start()            # an accepted frame, an edit, an undo: coalesced

    def _follow(self) -> None:
        panel = getattr(self.window, "recon_panel", None)
        s = self.window.session
        if s is None or (panel is not None and not panel.follow.isChecked()):
            return
        if len(s.annotated_frames()) >= 2:
            self.run("annotated")

    def run(self, frames="annotated") -> None:
        s = self.window.session
        if s is None:
            return
        path = str(s.path)

        def work():
            from sonardesk.core.recon import ReconParams, reconstruct, store
            from sonardesk.core.recon.graph import elevation_extent
            with Session.open(path, check=False) as own:
                params = ReconParams(aperture_v=elevation_extent(own.spec))
                rep = reconstruct(own, frames, params)
                store(own, rep, params, frames)
                return rep.to_dict()
        self.message.emit("reconstructing…")
        self.call.call(work, self._done)

    def _done(self, result) -> None:
        s = self.window.session
        if isinstance(result, Exception):
            msg = user_message(result)
            if msg is None:
                self.window.show_error(result)
                return
            self.message.emit(f"no reconstruction yet: {msg.split(': ', 1)[-1]}")
            return
        self.last = result
        if s is not None:
            s.events.reconstructions_changed.emit()
        pol = getattr(self.window.proposal_panel, "policy", None)
        done = pol is not None and pol.stopped and pol.stopped.startswith("N_thresh")
        self.message.emit(("Done (N_thresh frames in). " if done else "") + summary(result))
