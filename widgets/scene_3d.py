"""The 3D pane: seabed, trajectory, vehicle, the sonar fan at the current frame, true objects, and
layers later methods add (landmarks, point clouds, fitted CAD models).

Display axes are (east, north, up) = (y, x, -z) of NED so the view is right-handed with z up.
Renders only on model events, coalesced by one timer under a budget. VTK draws it in a native child
window (native_plotter.py), so grab_with_3d below is the way to take a picture of a window holding it.
"""

from __future__ import annotations


import time

import numpy as np
import pyvista as pv
from PySide6 import QtCore, QtGui, QtWidgets

from sonardesk.core.session import Session
from sonardesk.core.session.ground_truth import GroundTruth
from sonardesk.core.sim.runner import load_npz
from sonardesk.core.sonar.geometry import polar_to_sonar, sonar_to_world
from sonardesk.widgets.native_plotter import NativeQtPlotter

# the simulator's object classes (ground truth); labelled classes take the session's colours
RENDER_SHARE = 0.15      # the most of the GUI thread the 3D pane's updates take while frames stream in
# renderer strings of OpenGL done on the CPU: there multisampling costs two to three times a render
SOFTWARE_GL = ("llvmpipe", "softpipe", "software rasterizer", "swiftshader", "swr")
CLASS_COLORS = {"x": "orange", "square": "gold", "triangle": "tomato", "t": "violet", "cinder": "khaki",
                "pole": "limegreen", "boat hull": "indianred", "stone": "lightseagreen", "fish": "yellow",
                "swimmer": "deepskyblue", "wharf": "mediumpurple", "structure": "orange", "pipeline": "silver"}


def to_display(p: np.ndarray) -> np.ndarray:
    p = np.asarray(p, float)
    return np.stack([p[..., 1], p[..., 0], -p[..., 2]], -1)


class Scene3D(QtWidgets.QWidget):
    CAMERAS = ("follow vehicle", "top", "free")

    def __init__(self, session: Session | None = None, parent=None):
        super().__init__(parent)
        self.session: Session | None = None
        self.plotter = NativeQtPlotter(self)
        self.plotter.set_background("#1b1d23")
        self.camera_box = QtWidgets.QComboBox()
        self.camera_box.addItems(self.CAMERAS)
        self.camera_box.setCurrentText("top")
        self.camera_box.currentTextChanged.connect(lambda _: self._place_camera(reset=True))
        bar = QtWidgets.QHBoxLayout()
        bar.addWidget(QtWidgets.QLabel("Camera"))
        bar.addWidget(self.camera_box)
        bar.addStretch(1)
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addLayout(bar)
        lay.addWidget(self.plotter.interactor, 1)
        # every update of the pane (a render asked for, the vehicle following the frame, the live track)
        # goes through one timer, so that they share one budget (see _update)
        self._update_timer = QtCore.QTimer(self, singleShot=True, interval=30, timeout=self._update)
        self._frame_wanted = False
        self._vehicle_actor = None
        self._fan_actor = None
        self._track_dirty = False
        self._cost_s = 0.0                     # recent cost of an update of the pane (smoothed)
        self.software_gl: bool | None = None   # known after the first render
        self.layers: dict[str, object] = {}
        self.set_session(session)

    # --- session ---------------------------------------------------------------------
    def set_session(self, session: Session | None) -> None:
        if self.session is not None:
            self.session.events.current_frame.disconnect(self._on_frame)
            self.session.events.nav_changed.disconnect(self._nav_changed)
            self.session.events.semantic_map_changed.disconnect(self._draw_semantic_map)
            self.session.events.reconstructions_changed.disconnect(self._latest_reconstruction)
            self.session.events.field_maps_changed.disconnect(self._latest_field_map)
            self.session.events.marks_changed.disconnect(self.draw_marks)
        self.session = session
        if session is not None:
            session.events.current_frame.connect(self._on_frame)
            session.events.nav_changed.connect(self._nav_changed)
            session.events.semantic_map_changed.connect(self._draw_semantic_map)
            session.events.reconstructions_changed.connect(self._latest_reconstruction)
            session.events.field_maps_changed.connect(self._latest_field_map)
            session.events.marks_changed.connect(self.draw_marks)
        self.field_run: int | None = None
        self.field_before = False
        self.rebuild()

    def rebuild(self) -> None:
        pl = self.plotter
        pl.clear()
        self.layers.clear()
        self._vehicle_actor = self._fan_actor = None
        s = self.session
        if s is None:
            self.request_render()
            return
        gt = GroundTruth(s)
        sb = gt.scene("seabed") if gt else None
        if sb is not None:
            d = load_npz(sb)
            X, Y = np.meshgrid(d["x"], d["y"], indexing="ij")
            grid = pv.StructuredGrid(Y, X, -d["depth"])
            grid["depth (m)"] = d["depth"].ravel(order="F")
            self.layers["seabed"] = pl.add_mesh(grid, scalars="depth (m)", cmap="cividis", show_scalar_bar=False,
                                                opacity=0.9, name="seabed", render=False)
        meshes = gt.scene("meshes") if gt else None
        if meshes is not None:
            m = load_npz(meshes)
            for o in gt.objects():
                k = o["index"]
                if o.get("moving"):
                    continue
                faces = np.hstack([np.full((len(m[f"f{k}"]), 1), 3), m[f"f{k}"]]).ravel()
                mesh = pv.PolyData(to_display(m[f"v{k}"]), faces)
                self.layers[f"object {k}"] = pl.add_mesh(mesh, color=CLASS_COLORS.get(o["class"], "white"),
                                                         name=f"object {k}", render=False)
        self._draw_track()
        truth = s.nav_truth()
        if len(truth) > 1:
            self.layers["true trajectory"] = pl.add_mesh(pv.lines_from_points(to_display(truth.xyz)), color="white",
                                                         line_width=1, opacity=0.5, name="true trajectory", render=False)
        pl.add_axes()
        self.draw_marks()
        self._draw_semantic_map()
        self.draw_reconstruction()
        self.draw_field_map(self.field_run, self.field_before)

    def _draw_track(self) -> None:
        """The navigation track, at most 5,000 points drawn (a long live dive would otherwise cost O(n) a time)."""
        nav = self.session.nav
        if len(nav) > 1:
            xyz = nav.xyz if len(nav) <= 5000 else np.vstack([nav.xyz[::len(nav) // 5000 + 1], nav.xyz[-1:]])
            self.layers["trajectory"] = self.plotter.add_mesh(pv.lines_from_points(to_display(xyz)), color="cyan",
                                                              line_width=2, name="trajectory", render=False)

    def _nav_changed(self) -> None:
        if self.session is not None and self.session.recording:
            self._track_dirty = True            # a live dive: only the track grew; drawn with the vehicle, at its rate
            self._schedule(100)
        else:
            self.rebuild()

    def draw_marks(self) -> None:
        """The pilot's target marks: magenta spheres with their names."""
        for k in ("marks", "mark names"):
            if k in self.layers:
                self.plotter.remove_actor(self.layers.pop(k))
        marks = [m for m in self.session.marks() if m.xyz is not None] if self.session is not None else []
        if marks:
            pts = to_display(np.array([m.xyz for m in marks]))
            self.layers["marks"] = self.plotter.add_mesh(pv.PolyData(pts), color="magenta", point_size=14,
                                                         render_points_as_spheres=True, name="marks", render=False)
            self.layers["mark names"] = self.plotter.add_point_labels(pts, [m.name for m in marks], font_size=12,
                                                                      text_color="magenta", shape=None,
                                                                      always_visible=True, name="mark names")
        self.request_render()

    def _latest_reconstruction(self) -> None:
        self.draw_reconstruction()

    def draw_reconstruction(self, recon_id: int | None = None) -> None:
        """A stored reconstruction (default: the latest): landmarks (colour = sigma), ellipsoids, poses, arcs."""
        from sonardesk.core.recon.graph import elevation_extent

        from .recon_layers import draw_reconstruction
        s = self.session
        stored = None
        if s is not None:
            runs = s.reconstructions()
            stored = next((r for r in runs if r[0] == recon_id), runs[-1] if runs else None)
        draw_reconstruction(self.plotter, self.layers, stored,
                            elevation_extent(s.spec) if s is not None else 0.0)
        self.request_render()
        self._update_vehicle()
        self._place_camera(reset=True)
        self.request_render()

    def _latest_field_map(self) -> None:
        self.draw_field_map(None, self.field_before)

    def draw_field_map(self, run_id: int | None = None, before: bool | None = None) -> None:
        """A stored field map (default: the latest): cloud by depth (or before registration), swath outlines,
        seabed surface, fitted CAD models over their points coloured by distance, pipelines."""
        from .map_layers import draw_field_map
        s = self.session
        if before is not None:
            self.field_before = bool(before)
        runs = s.field_maps() if s is not None else []
        run = next((r for r in runs if r.id == run_id), runs[-1] if runs else None)
        self.field_run = run.id if run is not None else None
        draw_field_map(self.plotter, self.layers, s, run, self.field_before)
        self._place_camera(reset=True)
        self.request_render()

    def show_before_registration(self, before: bool) -> None:
        self.draw_field_map(self.field_run, before)

    def _draw_semantic_map(self) -> None:
        """Classified objects: static ones as spheres, dynamic sightings as small points."""
        s = self.session
        m = s.store.get_json("semantic_map") if s is not None else None
        for name in [k for k in self.layers if k.startswith("map ")]:
            self.plotter.remove_actor(self.layers.pop(name))
        if not m:
            return
        colors = {c.name: c.color for c in s.classes()}
        for kind, size in (("static", 0.35), ("dynamic", 0.12)):
            by_class: dict[str, list] = {}
            for o in m.get(kind, []):
                by_class.setdefault(o["class"], []).append(o["xyz"])
            for cls, pts in by_class.items():
                cloud = pv.PolyData(to_display(np.array(pts)))
                glyphs = cloud.glyph(geom=pv.Sphere(radius=size), scale=False, orient=False)
                self.layers[f"map {kind} {cls}"] = self.plotter.add_mesh(glyphs, color=colors.get(cls, CLASS_COLORS.get(cls, "white")),
                                                                         name=f"map {kind} {cls}", render=False)
        self.request_render()

    def add_layer(self, name: str, mesh: pv.DataSet, **kw) -> None:
        """For later panels: landmarks, point clouds, CAD fits (display coordinates: see to_display)."""
        self.layers[name] = self.plotter.add_mesh(mesh, name=name, **{**kw, "render": False})
        self.request_render()

    # --- per frame -------------------------------------------------------------------
    def _on_frame(self, _idx: int) -> None:
        # the vehicle and fan follow the shown frame at most 10 times a second: at 20 Hz (playback, a live
        # dive) a software-rendered 3D pane would otherwise take the display's time
        self._frame_wanted = True
        self._schedule(100)

    def _schedule(self, at_least_ms: int) -> None:
        """Update the pane once, no sooner than at_least_ms and than its budget allows; requests that
        come meanwhile join the pending update (restarting the timer at each could put it off for good)."""
        if not self._update_timer.isActive():
            gap_ms = int(1e3 * self._cost_s / RENDER_SHARE)
            self._update_timer.start(max(at_least_ms, gap_ms))

    def _update(self) -> None:
        t0 = time.perf_counter()
        if self.session is not None:
            if self._track_dirty:
                self._track_dirty = False
                self._draw_track()
            if self._frame_wanted:
                self._frame_wanted = False
                self._update_vehicle()
                if self.camera_box.currentText() == "follow vehicle":
                    self._place_camera(render=False)
        self.plotter.render()
        if self.software_gl is None:
            self._check_renderer()
        # software OpenGL takes tens of milliseconds a render: the next update waits long enough for the
        # pane to take at most RENDER_SHARE of the GUI thread (the sonar view comes first)
        dt = time.perf_counter() - t0
        self._cost_s = dt if self._cost_s == 0 else 0.7 * self._cost_s + 0.3 * dt

    def _check_renderer(self) -> None:
        """On OpenGL done by the CPU (no GPU, a remote desktop, Xvfb), render without multisampling: a
        render of the live scene takes about 13 ms instead of 33 ms on llvmpipe, and its rasteriser's
        threads would otherwise take CPU from the display and the live methods."""
        caps = self.plotter.ren_win.ReportCapabilities().lower()
        line = next((l for l in caps.splitlines() if "renderer string" in l), "")
        if not line:                # no context yet (the pane not shown): ask again at the next update
            return
        self.software_gl = any(k in line for k in SOFTWARE_GL)
        if self.software_gl and self.plotter.ren_win.GetMultiSamples():
            self.plotter.ren_win.SetMultiSamples(0)
            self.plotter.render()

    def fan_polygon(self) -> np.ndarray | None:
        """World points (NED) of the imaging-plane fan at the current frame: apex, then the far arc."""
        s = self.session
        if s is None or not len(s) or not len(s.nav):
            return None
        f = s.frames[s.current_index]
        pose = s.pose_of_frame(s.current_index)
        th = np.linspace(f.bearings[0], f.bearings[-1], 25)
        arc = polar_to_sonar(np.full_like(th, f.ranges[-1]), th, 0.0)
        pts = np.vstack([[0.0, 0.0, 0.0], arc])
        return sonar_to_world(pts, pose, f.mounting)

    def _update_vehicle(self) -> None:
        s = self.session
        if s is None or not len(s) or not len(s.nav):
            return
        pose = s.pose_of_frame(s.current_index)
        T = pose.matrix()
        nose = T[:3, :3] @ np.array([1.0, 0, 0])
        arrow = pv.Arrow(start=to_display(np.array(pose.xyz)), direction=to_display(nose), scale=1.2)
        self._vehicle_actor = self.plotter.add_mesh(arrow, color="red", name="vehicle", render=False)
        poly = self.fan_polygon()
        if poly is not None:
            n = len(poly)
            faces = np.hstack([[n], np.arange(n)])
            fan = pv.PolyData(to_display(poly), faces)
            self._fan_actor = self.plotter.add_mesh(fan, color="deepskyblue", opacity=0.25, name="fan", render=False)

    def _place_camera(self, reset: bool = False, render: bool = True) -> None:
        pl = self.plotter
        mode = self.camera_box.currentText()
        s = self.session
        if mode == "top":
            pl.view_xy()
            if reset:
                pl.reset_camera(bounds=self.focus_bounds())
        elif mode == "follow vehicle" and s is not None and len(s) and len(s.nav):
            pose = s.pose_of_frame(s.current_index)
            T = pose.matrix()
            fwd = T[:3, :3] @ np.array([1.0, 0, 0])
            eye = np.array(pose.xyz) - 8 * fwd + np.array([0, 0, -5.0])
            pl.camera_position = [tuple(to_display(eye)), tuple(to_display(np.array(pose.xyz) + 4 * fwd)), (0, 0, 1)]
        elif reset:
            pl.reset_camera()
        if render:
            self.request_render()

    def focus_bounds(self) -> tuple | None:
        """Bounds of the trajectory and objects (the seabed may be far larger than the dive)."""
        s = self.session
        pts = []
        if s is not None and len(s.nav):
            pts.append(to_display(s.nav.xyz))
        if s is not None:
            objs = GroundTruth(s).objects()
            if objs:
                pts.append(to_display(np.array([o["position"] for o in objs])))
        if not pts:
            return None
        p = np.vstack(pts)
        lo, hi = p.min(0) - 3.0, p.max(0) + 3.0
        return (lo[0], hi[0], lo[1], hi[1], lo[2], hi[2])

    def request_render(self) -> None:
        self._schedule(30)

    def screenshot(self) -> np.ndarray:
        self.plotter.render()
        return self.plotter.screenshot(return_img=True)

    def close(self) -> bool:
        self.plotter.close()
        return super().close()


def grab_with_3d(widget: QtWidgets.QWidget) -> QtGui.QPixmap:
    """widget.grab(), with each visible 3D pane's render painted where it sits: the pane is a native
    window that VTK draws, so Qt's own grab leaves it blank."""
    pix = widget.grab()
    painter = QtGui.QPainter(pix)
    try:
        for pane in widget.findChildren(Scene3D):
            view = pane.plotter.interactor
            if not view.isVisible() or view.width() < 2 or view.height() < 2:
                continue
            img = np.ascontiguousarray(pane.screenshot()[..., :3])
            h, w = img.shape[:2]
            qimg = QtGui.QImage(img.data, w, h, 3 * w, QtGui.QImage.Format_RGB888)
            at = view.mapTo(widget, QtCore.QPoint(0, 0))
            painter.drawImage(QtCore.QRect(at, view.size()), qimg)
    finally:
        painter.end()
    return pix
