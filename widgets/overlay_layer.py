"""The base of everything drawn over the sonar view (ground truth, segments, features, marks, measure)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from sonardesk.core.sonar import PolarFrame

if TYPE_CHECKING:
    from .sonar_view import SonarView


class OverlayLayer:
    """Something drawn over the frame. Subclasses add items to `view.plot` in attach() and redraw in update()."""

    name = "overlay"

    def __init__(self):
        self.view: SonarView | None = None
        self.visible = True

    def attach(self, view: "SonarView") -> None:
        self.view = view

    def detach(self) -> None:
        self.view = None

    def update(self, frame: PolarFrame | None) -> None:
        """Redraw for this frame (also called when the view mode or geometry changes)."""

    def set_visible(self, on: bool) -> None:
        self.visible = on
        if self.view is not None:
            self.update(self.view.frame)
