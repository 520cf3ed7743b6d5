"""A stored field map out: the world model (seabed surface, CAD meshes at their fitted poses, pipelines as
tubes) as glTF, PLY or a VTK multiblock through pyvista/VTK's writers, plus the structure list and the
field graph as JSON beside it (or alone, for .json). NED coordinates (x north, y east, z down), metres."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import InputError, NotFound

FORMATS = (".gltf", ".glb", ".ply", ".vtm", ".json")


def _run(session, run_id: int | None):
    runs = session.field_maps()
    if not runs:
        raise NotFound(f"{session.store.path.name}: holds no field map (run `sonardesk map` first)")
    run = runs[-1] if run_id is None else next((r for r in runs if r.id == run_id), None)
    if run is None:
        raise NotFound(f"{session.store.path.name}: no field map {run_id} (there are {', '.join(str(r.id) for r in runs)})")
    return run


def world_blocks(session, run_id: int | None = None):
    import pyvista as pv
    run = _run(session, run_id)
    arr = session.field_map_arrays(run.id)
    models = {m.name: m for m in session.cad_models()}
    blocks = pv.MultiBlock()
    faces = arr["seabed_faces"]
    blocks["seabed"] = pv.PolyData(arr["seabed_points"].astype(float), np.hstack([np.full((len(faces), 1), 3), faces]).ravel())
    for f in run.result.get("fits", []):
        m = models.get(f["model"])
        if m is None:
            continue
        T = np.asarray(f["matrix"])
        v = m.vertices @ T[:3, :3].T + T[:3, 3]
        name = f["model"]
        k = 2
        while name in blocks.keys():
            name, k = f"{f['model']} {k}", k + 1
        blocks[name] = pv.PolyData(v, np.hstack([np.full((len(m.faces), 1), 3), m.faces]).ravel())
    for i, p in enumerate(run.result.get("graph", {}).get("pipelines", [])):
        a, b = np.asarray(p["from"]), np.asarray(p["to"])
        blocks[f"pipeline {i}"] = pv.Tube(pointa=a, pointb=b, radius=max(p["radius_m"], 0.02), n_sides=12).triangulate()
    return run, blocks


def manifest(run) -> dict:
    return {"frame": "world NED (x north, y east, z down), metres", "run": run.id,
            "structures": [{"model": f["model"], "matrix": f["matrix"], "pose": f["pose"], "median_distance_m": f["median_m"],
                            "mean_distance_m": f["mean_m"]} for f in run.result.get("fits", [])],
            "graph": run.result.get("graph", {}), "world": run.result.get("world", {})}


def export(session, out: str | Path, run_id: int | None = None) -> list[Path]:
    """Write the world model to `out` (by its suffix) and its manifest to OUT.json. Returns the files."""
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise InputError(f"{out}: export a field map as {', '.join(FORMATS)}")
    run, blocks = world_blocks(session, run_id)
    side = out.with_suffix(".json") if suffix != ".json" else out
    side.write_text(json.dumps(manifest(run), indent=1))
    if suffix == ".json":
        return [out]
    if suffix == ".vtm":
        blocks.save(str(out))
    elif suffix == ".ply":
        import pyvista as pv
        pv.merge([blocks[k] for k in blocks.keys()]).save(str(out))
    else:
        import pyvista as pv
        pl = pv.Plotter(off_screen=True)
        for name in blocks.keys():
            pl.add_mesh(blocks[name], name=name)
        pl.export_gltf(str(out))
        pl.close()
    return [out, side]
