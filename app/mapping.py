"""The window's side of field mapping: Build field map runs the whole pipeline in a worker (its own
connection to the session file, progress by stage, cancel keeps nothing), then keeps the result through
the window's session (one undoable command); Add model reads a mesh file into the session's catalogue;
Export writes the world model."""

from __future__ import annotations

from PySide6 import QtWidgets

from sonardesk.core.mapping import build_field_map, store
from sonardesk.core.mapping.pipeline import STAGES
from sonardesk.core.session import Session


def install(window) -> "MappingActions":
    """The Mapping panel in the window, and what its buttons do."""
    from sonardesk.widgets.mapping_panel import MappingPanel
    window.mapping_panel = MappingPanel()
    window.add_panel("Mapping", window.mapping_panel)
    return MappingActions(window, window.mapping_panel)


class MappingActions:
    def __init__(self, window, panel):
        self.window, self.panel = window, panel
        panel.build_requested.connect(self.build)
        panel.add_model_requested.connect(self.add_model)
        panel.export_requested.connect(self.export)
        self.last_report = None

    def build(self, params, models) -> None:
        w = self.window
        if w.session is None:
            return w.show_error("open a session first")
        if not models:
            return w.show_error("tick at least one catalogue model to look for")
        path = str(w.session.path)

        def job(progress):
            def staged(stage, done, total):
                k = STAGES.index(stage) if stage in STAGES else 0
                return progress(int(1000 * (k + done / max(total, 1)) / len(STAGES)), 1000)
            with Session.open(path, check=False) as s:
                return build_field_map(s, models, params, staged)

        def done(rep):
            self.last_report = rep
            if w.session is None or str(w.session.path) != path:
                return
            run_id = store(w.session, rep)
            found = [d.model for d in rep.detections if d.found]
            w.statusBar().showMessage(f"field map #{run_id}: {len(rep.swaths)} swaths, found "
                                      f"{', '.join(found) or 'no structure'}; world model "
                                      f"{rep.world.stats['compression']:.0f}x smaller than the cloud", 15000)
        w.run_job("Building the field map (cloud, registration, recognition, fitting, world model)…", job, done,
                  on_cancel=lambda msg: w.statusBar().showMessage(f"{msg}; nothing was stored", 10000))

    def add_model(self, path: str | None = None) -> None:
        w = self.window
        if w.session is None:
            return w.show_error("open a session first")
        if path is None:
            path, _ = QtWidgets.QFileDialog.getOpenFileName(w, "Add a CAD model", "", "Meshes (*.stl *.obj *.ply)")
            if not path:
                return
        from sonardesk.core.mapping.catalogue import add_to_session
        try:
            m = add_to_session(w.session, path)
        except Exception as e:        # noqa: BLE001  (show_error: the one-line message, or a bug report)
            return w.show_error(e)
        w.statusBar().showMessage(f"added {m.name} to this session's catalogue (r {m.r_model:.2f} m)", 8000)

    def export(self, run_id: int, out: str | None = None) -> None:
        w = self.window
        if w.session is None:
            return
        if out is None:
            out, _ = QtWidgets.QFileDialog.getSaveFileName(w, "Export the world model", "world.gltf",
                                                           "glTF (*.gltf *.glb);;PLY (*.ply);;VTK multiblock (*.vtm);;JSON (*.json)")
            if not out:
                return
        from sonardesk.core.mapping.export import export
        try:
            files = export(w.session, out, run_id if run_id and run_id > 0 else None)
        except Exception as e:        # noqa: BLE001
            return w.show_error(e)
        w.statusBar().showMessage("exported " + ", ".join(str(f) for f in files), 10000)
