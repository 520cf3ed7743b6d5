"""The semantic-landmarks paper's experiments on the simulated oilfield: Table I (distances between the
reconstructed structures and their fitted CAD models after each step), the navigation correction, the
recognition (3 of 3 and the decoy rejected) and its time, the registration times and the world model's
size against the raw cloud. `sonardesk map experiment table1` prints it."""

from __future__ import annotations

import resource
import time
from pathlib import Path

from .catalogue import load_catalogue
from .evaluate import evaluate
from .pipeline import MapParams, build_field_map

GOALS = {"step2_median_m": 0.02, "recognition_s": 10.0, "registration_s": 2.0, "compression": 100.0,
         "seabed_rms_m": 0.03}


def oilfield_session(path: str | Path | None = None, seed: int = 0, progress=None) -> Path:
    """A simulated full-coverage oilfield: `path` if given, else one cached per seed (simulated once)."""
    if path is not None:
        return Path(path)
    from platformdirs import user_cache_dir
    out = Path(user_cache_dir("sonardesk")) / f"oilfield-seed{seed}.sdk"
    if not out.exists():
        out.parent.mkdir(parents=True, exist_ok=True)
        from ..sim.runner import simulate
        simulate("oilfield", out, seed=seed, progress=(lambda d, t: progress("simulate", d, t)) if progress else None).close()
    return out


def table1(session_path: str | Path | None = None, params: MapParams | None = None, catalogue_dir=None,
           progress=None) -> dict:
    from ..session import Session
    path = oilfield_session(session_path, progress=progress)
    t0 = time.perf_counter()
    with Session.open(path) as s:
        rep = build_field_map(s, load_catalogue(catalogue_dir), params, progress)
        ev = evaluate(s, rep)
        frames = len(s) if rep.params.frames is None else rep.params.frames[1] - rep.params.frames[0] + 1
    wall = time.perf_counter() - t0
    x0, x1, y0, y1 = rep.field_map.bounds
    table = [{k: r[k] for k in ("model", "size", "step1_median_m", "step1_mean_m", "step2_median_m", "step2_mean_m",
                                "paper", "position_error_cm", "yaw_error_deg", "tilt_deg", "points")}
             for r in ev["structures"]]
    reg = [{"model": r["model"], "seconds_4d": r["seconds_4d"], "seconds_icp": r["seconds_icp"],
            "seconds": r["seconds_4d"] + r["seconds_icp"]} for r in ev["structures"]]
    return {
        "session": str(path), "frames": frames, "points": len(rep.cloud), "swaths": len(rep.swaths),
        "map_extent_m": [x1 - x0, y1 - y0],
        "table1": table,
        "navigation_correction": [{k: r.get(k) for k in ("swath", "shift_m", "true_correction_m", "residual_ne_cm",
                                                          "residual_cm", "rms_before_cm", "rms_after_cm", "rms_depth_after_cm")}
                                  for r in ev["swaths"]],
        "recognition": {"rows": ev["recognition"], "all_correct": ev["all_correct"],
                        "found": sum(r["found"] for r in ev["recognition"] if r["in_field"]),
                        "in_field": sum(r["in_field"] for r in ev["recognition"]),
                        "decoys_rejected": sum((not r["found"]) for r in ev["recognition"] if not r["in_field"]),
                        "decoys": sum((not r["in_field"]) for r in ev["recognition"]),
                        "seconds": rep.seconds["recognition"], "delta_ne_m": rep.params.recognition.delta_ne},
        "registration": reg,
        "world_model": {k: rep.world.stats[k] for k in ("raw_points", "raw_bytes", "world_bytes", "compression",
                                                         "seabed_rms_m", "seabed_triangles", "catalogue_bytes")
                        } | {"seabed_vs_truth_rms_m": rep.world.stats.get("seabed_vs_truth_rms_m"),
                             "graph_edges": rep.world.graph()["edges"]},
        "seconds": rep.seconds, "wall_s": wall,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "goals": GOALS,
        "paper": {"recognition": "30 s for the two small structures, up to 9 min for the large one",
                  "registration": "1-15 min each", "world_model": "500 MB -> 5 MB", "shifts": "up to 38 cm N, 18 cm E"},
    }
