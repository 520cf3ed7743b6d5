"""A reconstruction out: landmarks with covariances and the fitted object pose as JSON; the scene
(landmarks, 3-sigma ellipsoids, sonar poses, the fitted CAD mesh) as PLY or VTK multiblock through
pyvista/VTK's writers, or glTF through VTK's exporter (needs an off-screen render context)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import InputError


def scene_blocks(result: dict, fit: dict | None = None, model=None):
    import pyvista as pv
    blocks = pv.MultiBlock()
    lms = {int(k): np.array(v) for k, v in result["landmarks"].items()}
    covs = {int(k): np.array(v) for k, v in result["covariances"].items()}
    if lms:
        pts = pv.PolyData(np.array(list(lms.values())))
        pts["landmark"] = np.array(list(lms))
        pts["sigma_m"] = np.array([np.sqrt(np.linalg.eigvalsh(covs[k]).max()) for k in lms])
        blocks["landmarks"] = pts
        ells = []
        for k, c in lms.items():
            w, V = np.linalg.eigh(covs[k])
            s = pv.Sphere(radius=1.0, theta_resolution=12, phi_resolution=8)
            s.points = s.points @ (V @ np.diag(3 * np.sqrt(np.maximum(w, 1e-12)))).T + c
            ells.append(s)
        blocks["ellipsoids_3sigma"] = pv.merge(ells)
    poses = [np.array(v) for v in result.get("poses", {}).values()]
    if poses:
        blocks["sonar_poses"] = pv.PolyData(np.array([T[:3, 3] for T in poses]))
    if fit is not None and model is not None:
        T = np.array(fit["matrix"])
        faces = np.hstack([np.full((len(model.faces), 1), 3), model.faces]).ravel()
        blocks[f"fitted_{model.name}"] = pv.PolyData(model.vertices @ T[:3, :3].T + T[:3, 3], faces)
    return blocks


def export(result: dict, inputs: dict, out: str | Path, fit: dict | None = None, model=None) -> Path:
    """NED coordinates (x north, y east, z down), metres, in every format."""
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix == ".json":
        out.write_text(json.dumps({"frame": "world NED (x north, y east, z down), metres",
                                   "landmarks": [{"id": int(k), "xyz": v, "covariance": result["covariances"][k]}
                                                 for k, v in result["landmarks"].items()],
                                   "poses": result.get("poses", {}), "frames": inputs.get("frames", []),
                                   "object_fit": fit, "unconstrained": result.get("unconstrained", [])}, indent=1))
        return out
    blocks = scene_blocks(result, fit, model)
    if suffix == ".vtm":
        blocks.save(str(out))
    elif suffix == ".ply":
        import pyvista as pv
        parts = [b.extract_surface() if not isinstance(b, pv.PolyData) else b for b in blocks if b is not None]
        pv.merge(parts).save(str(out))
    elif suffix in (".gltf", ".glb"):
        import pyvista as pv
        pl = pv.Plotter(off_screen=True)
        for name in blocks.keys():
            pl.add_mesh(blocks[name], name=name)
        pl.export_gltf(str(out))
        pl.close()
    else:
        raise InputError(f"{out}: export as .json, .ply, .vtm or .gltf")
    return out
