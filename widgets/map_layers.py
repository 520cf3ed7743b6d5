"""What a field map looks like in the 3D pane: the registered cloud coloured by depth (or as the navigation
put it, before registration), the outline of every swath, the seabed surface of the world model, the CAD
models at their fitted poses over their points coloured by the distance to the model, and the pipelines."""

from __future__ import annotations

import numpy as np
import pyvista as pv

MAX_DRAWN = 250_000
SWATH_COLORS = ["#8ecae6", "#ffb703", "#90be6d", "#f28482", "#cdb4db", "#f9c74f", "#43aa8b", "#f3722c"]


def _display(p: np.ndarray) -> np.ndarray:
    """NED -> the pane's (east, north, up), as scene_3d.to_display."""
    p = np.asarray(p, float)
    return np.stack([p[..., 1], p[..., 0], -p[..., 2]], -1)


def _faces(f: np.ndarray) -> np.ndarray:
    return np.hstack([np.full((len(f), 1), 3), f]).ravel()


def swath_outline(xy: np.ndarray) -> np.ndarray | None:
    import cv2
    if len(xy) < 3:
        return None
    hull = cv2.convexHull(xy.astype(np.float32)).reshape(-1, 2)
    return np.vstack([hull, hull[:1]]).astype(float)


def cloud_points(run, arrays: dict, before: bool) -> tuple[np.ndarray, np.ndarray]:
    """(points NED, swath) of the stored display cloud; before=True takes each swath's shift back off."""
    pts = arrays["cloud"].astype(float)
    sw = arrays["cloud_swath"].astype(int)
    if before and "cloud_correction" in arrays:
        return pts - arrays["cloud_correction"].astype(float), sw
    if before:
        shifts = {s["swath"]: (s["north_m"], s["east_m"], s["depth_m"]) for s in run.result.get("shifts", [])}
        off = np.array([shifts.get(k, (0, 0, 0)) for k in range(int(sw.max()) + 1)]) if len(sw) else np.zeros((0, 3))
        pts = pts - off[np.clip(sw, 0, None)] * (sw >= 0)[:, None]
    return pts, sw


def draw_field_map(plotter, layers: dict, session, run, before: bool = False) -> None:
    """Replace the 'field …' layers with the stored run (a StoredFieldMap), or clear them (run None)."""
    for name in [k for k in layers if k.startswith("field ")]:
        plotter.remove_actor(layers.pop(name))
    if run is None or session is None:
        return
    arr = session.field_map_arrays(run.id)
    pts, sw = cloud_points(run, arr, before)
    if len(pts) > MAX_DRAWN:
        keep = np.random.default_rng(0).choice(len(pts), MAX_DRAWN, replace=False)
        pts_d, sw_d = pts[keep], sw[keep]
    else:
        pts_d, sw_d = pts, sw
    cloud = pv.PolyData(_display(pts_d))
    cloud["depth (m)"] = pts_d[:, 2]
    layers["field cloud"] = plotter.add_mesh(cloud, scalars="depth (m)", cmap="viridis_r", point_size=2,
                                             render_points_as_spheres=False, name="field cloud",
                                             scalar_bar_args={"title": "depth (m)", "vertical": True,
                                                                               "position_x": 0.88, "position_y": 0.25,
                                                                               "height": 0.5, "width": 0.06}, render=False)
    for k in sorted(set(sw_d.tolist()) - {-1}):
        ring = swath_outline(pts_d[sw_d == k][:, :2])
        if ring is None:
            continue
        z = float(np.percentile(pts_d[sw_d == k][:, 2], 5))
        line = pv.lines_from_points(_display(np.c_[ring, np.full(len(ring), z - 0.05)]))
        layers[f"field swath {k}"] = plotter.add_mesh(line, color=SWATH_COLORS[k % len(SWATH_COLORS)], line_width=2,
                                                      name=f"field swath {k}", render=False)
    if "seabed_faces" in arr and len(arr["seabed_faces"]):
        bed = pv.PolyData(_display(arr["seabed_points"]), _faces(arr["seabed_faces"]))
        layers["field seabed"] = plotter.add_mesh(bed, color="#9c8f6a", opacity=0.35, show_edges=True,
                                                  edge_color="#5c5443", name="field seabed", render=False)
    models = {m.name: m for m in session.cad_models()}
    for k, f in enumerate(run.result.get("fits", [])):
        m = models.get(f["model"])
        if m is not None:
            T = np.asarray(f["matrix"])
            mesh = pv.PolyData(_display(m.vertices @ T[:3, :3].T + T[:3, 3]), _faces(m.faces))
            layers[f"field model {k}"] = plotter.add_mesh(mesh, color="orange", opacity=0.45, name=f"field model {k}", render=False)
        sp = arr.get(f"fit{k}_points")
        if sp is not None and len(sp):
            c = pv.PolyData(_display(sp))
            c["distance to model (cm)"] = 100 * arr[f"fit{k}_distance"].astype(float)
            layers[f"field fit points {k}"] = plotter.add_mesh(
                c, scalars="distance to model (cm)", cmap="coolwarm", clim=(0, 10), point_size=4,
                name=f"field fit points {k}", show_scalar_bar=k == 0,
                scalar_bar_args={"title": "distance to model (cm)", "position_x": 0.05, "position_y": 0.04, "width": 0.4}, render=False)
    for i, p in enumerate(run.result.get("graph", {}).get("pipelines", [])):
        tube = pv.Tube(pointa=_display(np.asarray(p["from"])), pointb=_display(np.asarray(p["to"])),
                       radius=max(p["radius_m"], 0.03), n_sides=12)
        layers[f"field pipeline {i}"] = plotter.add_mesh(tube, color="silver", name=f"field pipeline {i}", render=False)


def field_bounds(session, run) -> tuple | None:
    if run is None:
        return None
    m = run.result.get("map", {})
    if not m:
        return None
    x0, y0, r = m["x0"], m["y0"], m["res"]
    nx, ny = m["shape"]
    return (y0, y0 + ny * r, x0, x0 + nx * r, -20.0, 0.0)
