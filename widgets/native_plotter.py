"""A pyvista plotter drawn in a native child window (VTK's own QVTKRenderWindowInteractor, QWidget base).

pyvistaqt's QtInteractor is a QOpenGLWidget: one of those in a window makes Qt compose the whole
window through OpenGL at every repaint. With the sonar view repainting 20 times a second that
composition cost about a third of a core on software OpenGL (llvmpipe), even with the 3D pane never
rendering. A native child window is drawn by VTK alone and costs the rest of the window nothing.
"""

from __future__ import annotations

import pyvista as pv
from pyvista.plotting.plotter import BasePlotter
from pyvista.plotting.render_window_interactor import RenderWindowInteractor
from vtkmodules.qt.QVTKRenderWindowInteractor import QVTKRenderWindowInteractor


class NativeQtPlotter(BasePlotter):
    """pyvista's plotting API over a native VTK widget; `interactor` is the widget to lay out."""

    def __init__(self, parent=None, multi_samples: int | None = None):
        super().__init__()
        self.interactor = QVTKRenderWindowInteractor(parent)
        rw = self.interactor.GetRenderWindow()
        self.ren_win = rw                   # pyvista's render_window reads it
        rw.SetMultiSamples(pv.global_theme.multi_samples if multi_samples is None else multi_samples)
        for r in self.renderers:
            r.view_isometric()
            rw.AddRenderer(r)
        self.background_color = pv.global_theme.background
        self.iren = RenderWindowInteractor(self, interactor=rw.GetInteractor())
        self.iren.interactor.RemoveObservers("MouseMoveEvent")     # pyvista's picking hover: not used here
        self.iren.initialize()
        self.enable_trackball_style()
        self._first_time = False            # renders are ours to ask for (pyvista's show() never runs)

    def close(self) -> None:
        if getattr(self, "_closed", False):
            return
        widget = self.interactor
        super().close()
        widget.Finalize()                   # releases the native window's OpenGL context before Qt drops it
