"""What a reconstruction looks like in the 3D pane: landmarks as spheres coloured by their uncertainty,
their 3-sigma ellipsoids, the sonar poses used (small cones along the boresight), and the elevation arc
of every click: the locus of points with the clicked range and bearing, which is all the sonar knows.
Landmarks the views leave unconstrained are drawn as their (large) ellipsoid in orange."""

from __future__ import annotations

import numpy as np
import pyvista as pv

from sonardesk.core.sonar.geometry import polar_to_sonar

LANDMARK = "#ffd166"
UNCONSTRAINED = "#ff7f0e"
ARC = "#8ecae6"


def _display(p: np.ndarray) -> np.ndarray:
    """NED -> the pane's (east, north, up), as scene_3d.to_display."""
    p = np.asarray(p, float)
    return np.stack([p[..., 1], p[..., 0], -p[..., 2]], -1)


def ellipsoid(center: np.ndarray, cov: np.ndarray, k: float = 3.0) -> pv.PolyData:
    w, V = np.linalg.eigh((cov + cov.T) / 2)
    s = pv.Sphere(radius=1.0, theta_resolution=16, phi_resolution=12)
    A = V @ np.diag(k * np.sqrt(np.maximum(w, 1e-12)))
    pts = s.points @ A.T + center
    s.points = _display(pts)
    return s


def arcs(result: dict, inputs: dict, aperture_v: float, n: int = 15) -> pv.PolyData | None:
    """One polyline per click: (r, theta) at every elevation within the aperture, from its frame's pose."""
    lines, pts = [], []
    poses = {int(k): np.array(v) for k, v in result["poses"].items()}
    phis = np.linspace(-aperture_v / 2, aperture_v / 2, n)
    for c in inputs.get("clicks", []):
        T = poses.get(int(c["frame"]))
        if T is None:
            continue
        start = len(pts) * n
        lines.append(np.r_[n, np.arange(start, start + n)])
        pts.append(polar_to_sonar(c["r"], c["theta"], phis) @ T[:3, :3].T + T[:3, 3])
    if not pts:
        return None
    return pv.PolyData(_display(np.vstack(pts)), lines=np.concatenate(lines))


def draw_reconstruction(plotter, layers: dict, stored, aperture_v: float) -> None:
    """Replace the 'recon …' layers with the stored reconstruction (id, created, inputs, result), or clear them."""
    for name in [k for k in layers if k.startswith("recon ")]:
        plotter.remove_actor(layers.pop(name))
    if stored is None:
        return
    _, _, inputs, result = stored
    lms = {int(k): np.array(v) for k, v in result["landmarks"].items()}
    covs = {int(k): np.array(v) for k, v in result["covariances"].items()}
    bad = set(result.get("unconstrained", []))
    if lms:
        ok = [k for k in lms if k not in bad]
        if ok:
            cloud = pv.PolyData(_display(np.array([lms[k] for k in ok])))
            cloud["sigma (cm)"] = np.array([100 * np.sqrt(np.linalg.eigvalsh(covs[k]).max()) for k in ok])
            glyphs = cloud.glyph(geom=pv.Sphere(radius=0.06), scale=False, orient=False)
            layers["recon landmarks"] = plotter.add_mesh(glyphs, scalars="sigma (cm)", cmap="plasma", name="recon landmarks",
                                                         scalar_bar_args={"title": "landmark sigma (cm)"}, render=False)
        ell = pv.merge([ellipsoid(lms[k], covs[k]) for k in lms if k not in bad]) if ok else None
        if ell is not None:
            layers["recon ellipsoids"] = plotter.add_mesh(ell, color=LANDMARK, opacity=0.25, name="recon ellipsoids", render=False)
        if bad:
            ub = pv.merge([ellipsoid(lms[k], covs[k], 1.0) for k in bad])
            layers["recon unconstrained"] = plotter.add_mesh(ub, color=UNCONSTRAINED, opacity=0.3,
                                                             name="recon unconstrained", render=False)
    cones = []
    for T in (np.array(v) for v in result["poses"].values()):
        cones.append(pv.Cone(center=_display(T[:3, 3]), direction=_display(T[:3, :3] @ np.array([1.0, 0, 0])),
                             height=0.5, radius=0.15, resolution=12))
    if cones:
        layers["recon poses"] = plotter.add_mesh(pv.merge(cones), color="#06d6a0", name="recon poses", render=False)
    a = arcs(result, inputs, aperture_v)
    if a is not None:
        layers["recon arcs"] = plotter.add_mesh(a, color=ARC, line_width=1.5, opacity=0.8, name="recon arcs", render=False)
