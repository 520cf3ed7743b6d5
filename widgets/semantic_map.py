"""Top-down semantic map: the vehicle track and the classified objects placed in the world
(static objects merged across frames as large markers, dynamic sightings as small dots)."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6 import QtWidgets

from sonardesk.core.session import Session
from sonardesk.core.session.palette import UNLABELLED


def class_colors(session: Session | None) -> dict[str, str]:
    """Class name -> colour, as the session holds it (the Segments panel edits it)."""
    return {c.name: c.color for c in session.classes()} if session is not None else {}



class SemanticMapView(QtWidgets.QWidget):
    def __init__(self, session: Session | None = None, parent=None):
        super().__init__(parent)
        self.session: Session | None = None
        self.plot = pg.PlotWidget()
        self.plot.setAspectLocked(True)
        self.plot.setLabel("bottom", "east", units="m")
        self.plot.setLabel("left", "north", units="m")
        self.plot.addLegend()
        self.info = QtWidgets.QLabel("train the segment classifier to build the map")
        lay = QtWidgets.QVBoxLayout(self)
        lay.addWidget(self.plot, 1)
        lay.addWidget(self.info)
        self._vehicle = self._live = None
        self._stored_info = ""
        self.set_session(session)

    def set_session(self, session: Session | None) -> None:
        if self.session is not None:
            self.session.events.semantic_map_changed.disconnect(self.redraw)
            self.session.events.current_frame.disconnect(self._on_frame)
            self.session.events.live_map_changed.disconnect(self._draw_live)
            self.session.events.nav_changed.disconnect(self.redraw)
            self.session.events.marks_changed.disconnect(self.redraw)
        self.session = session
        if session is not None:
            session.events.nav_changed.connect(self.redraw)        # a live dive's track grows; a new mounting
            session.events.marks_changed.connect(self.redraw)
            session.events.semantic_map_changed.connect(self.redraw)
            session.events.current_frame.connect(self._on_frame)
            session.events.live_map_changed.connect(self._draw_live)
        self.redraw()

    def _draw_live(self) -> None:
        """Objects named on the live view, over the stored map: hollow circles (static), crosses (dynamic)."""
        s = self.session
        if s is None:
            return
        if self._live is None:
            self._live = pg.ScatterPlotItem(pxMode=True)
            self._live.setZValue(20)
            self.plot.addItem(self._live)
        m = s.live_map
        colors = class_colors(s)
        spots = [{"pos": (o["xyz"][1], o["xyz"][0]), "size": 16, "symbol": "o", "brush": None,
                  "pen": pg.mkPen(colors.get(o["class"], UNLABELLED), width=2)} for o in m["static"]]
        spots += [{"pos": (o["xyz"][1], o["xyz"][0]), "size": 7, "symbol": "x", "pen": None,
                   "brush": colors.get(o["class"], UNLABELLED)} for o in m["dynamic"][-100:]]
        self._live.setData(spots)
        self.live_info = f"live: {len(m['static'])} static objects, {len(m['dynamic'])} dynamic sightings"
        self.info.setText(self.live_info if not (s.store.get_json("semantic_map") or {}) else
                          f"{self._stored_info}; {self.live_info}")

    def redraw(self) -> None:
        self.plot.clear()
        self._vehicle = self._live = None
        self._stored_info = ""
        self.info.setText("train the segment classifier to build the map" if self.session is None or
                          len(self.session.nav) else "no navigation in this session: nothing to place on a map")
        s = self.session
        if s is None:
            return
        if len(s.nav):
            xyz = s.nav.xyz[:: len(s.nav) // 5000 + 1]          # at most ~5,000 points: a long live dive stays cheap
            self.plot.plot(xyz[:, 1], xyz[:, 0], pen=pg.mkPen("#00d0ff", width=1), name="track")
        m = s.store.get_json("semantic_map") or {}
        colors = class_colors(s)
        n_static = len(m.get("static", []))
        for kind, size in (("static", 14), ("dynamic", 5)):
            by: dict[str, list] = {}
            for o in m.get(kind, []):
                by.setdefault(o["class"], []).append(o["xyz"])
            for cls, pts in by.items():
                p = np.array(pts)
                self.plot.plot(p[:, 1], p[:, 0], pen=None, symbol="o" if kind == "static" else "t", symbolSize=size,
                               symbolBrush=colors.get(cls, UNLABELLED), name=f"{cls} ({kind}, {len(p)})")
        if m:
            self._stored_info = f"{n_static} static objects, {len(m.get('dynamic', []))} dynamic sightings"
            self.info.setText(self._stored_info)
        marks = [m for m in s.marks() if m.xyz is not None]
        if marks:
            self.plot.plot([m.xyz[1] for m in marks], [m.xyz[0] for m in marks], pen=None, symbol="t1", symbolSize=14,
                           symbolBrush=(255, 80, 200, 120), symbolPen=pg.mkPen((255, 80, 200), width=2),
                           name=f"marks ({len(marks)})")
            for m in marks:
                t = pg.TextItem(m.name, color=(255, 120, 220), anchor=(0.5, 1.5))
                t.setPos(m.xyz[1], m.xyz[0])
                self.plot.addItem(t)
        self._on_frame(s.current_index if len(s) else 0)
        if s.live_map["static"] or s.live_map["dynamic"]:
            self._draw_live()

    def _on_frame(self, idx: int) -> None:
        s = self.session
        if s is None or not len(s.nav) or not len(s):
            return
        p = s.pose_of_frame(idx)
        if self._vehicle is None:
            self._vehicle = pg.ScatterPlotItem(size=12, symbol="s", brush="r")
            self.plot.addItem(self._vehicle)
        self._vehicle.setData([p.xyz[1]], [p.xyz[0]])
