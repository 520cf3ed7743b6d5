"""The semantic-landmarks paper on the simulated oilfield (full coverage of the 50 x 34 m field): Table I,
the navigation correction, recognition (3 of 3, the decoy rejected) and its time at Delta_NE = 8 cm, the
4D + ICP time per structure with the two ICP back-ends compared (small_gicp, scipy), the world model's size
and seabed error, and the whole pipeline's wall time and peak memory at 1/4, 1/2 and all of the field.

    .venv/bin/python benchmarks/bench_mapping.py [--session oilfield.sdk] [--repeat 3]

Without --session the oilfield is simulated once into the user cache (about 15 minutes)."""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from _util import emit  # noqa: E402


def child(path: str, legs: int | None) -> dict:
    """One pipeline run over the first `legs` survey legs (None: all), in this process: wall and peak RSS."""
    import warnings
    warnings.filterwarnings("ignore")
    from sonardesk.core.mapping import MapParams
    from sonardesk.core.mapping.experiments import table1
    from sonardesk.core.mapping.swaths import swaths_of_session
    from sonardesk.core.session import Session
    frames = None
    with Session.open(path) as s:
        sw = swaths_of_session(s)
        if legs is not None:
            frames = (0, sw[min(legs, len(sw)) - 1].last)
        n_legs = len(sw) if legs is None else min(legs, len(sw))
    t0 = time.perf_counter()
    r = table1(path, MapParams(frames=frames))
    r["legs"] = n_legs
    r["wall_s"] = time.perf_counter() - t0
    r["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return r


def icp_backends(path: str, repeat: int) -> list[dict]:
    """Each found structure fitted with both ICP back-ends: median time and distances, pose error."""
    import warnings
    from dataclasses import replace
    warnings.filterwarnings("ignore")
    from sonardesk.core.mapping import build_field_map, load_catalogue
    from sonardesk.core.mapping.evaluate import evaluate
    from sonardesk.core.mapping.fine_registration import FineParams, fit_structure
    from sonardesk.core.mapping.recognition import seabed_map
    from sonardesk.core.mapping.elevation import ElevationMap
    from sonardesk.core.session import Session
    from sonardesk.core.session.ground_truth import GroundTruth
    out = []
    with Session.open(path) as s:
        cat = load_catalogue()
        rep = build_field_map(s, cat)
        ev = evaluate(s, rep)
        anchor = -np.array(ev["swaths"][0]["nav_drift_m"])
        truth = {o["name"]: o for o in GroundTruth(s).objects()}
        rp = rep.params.recognition
        rmap = ElevationMap.from_points(rep.cloud.xyz, rp.delta_ne)
        bed = seabed_map(rmap, rp.seabed_window)
        models = {m.name: m for m in cat}
        for d in rep.detections:
            if not d.found:
                continue
            for backend in ("small_gicp", "scipy"):
                times, fits = [], []
                for _ in range(repeat):
                    t0 = time.perf_counter()
                    f = fit_structure(rep.cloud.xyz, rmap, d.xy, models[d.model], replace(FineParams(), backend=backend), bed)
                    times.append(time.perf_counter() - t0)
                    fits.append(f)
                f = fits[-1]
                pos = np.asarray(truth[d.model]["position"]) - anchor if d.model in truth else None
                out.append({"model": d.model, "backend": backend, "median_s": statistics.median(times),
                            "seconds_4d": f.seconds_4d, "seconds_icp": f.seconds_icp,
                            "step2_median_cm": 100 * f.distances[0], "step2_mean_cm": 100 * f.distances[1],
                            "position_error_cm": None if pos is None else float(100 * np.linalg.norm(f.matrix[:3, 3] - pos))})
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--session")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--legs", type=int, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        json.dump(child(a.child, a.legs), sys.stdout, default=float)
        return
    from sonardesk.core.mapping.experiments import oilfield_session
    from sonardesk.core.mapping.swaths import swaths_of_session
    from sonardesk.core.session import Session
    path = str(oilfield_session(a.session))
    with Session.open(path) as s:
        n_legs = len(swaths_of_session(s))
    runs = {}
    for label, legs in (("quarter", max(round(n_legs / 4), 2)), ("half", max(round(n_legs / 2), 2)), ("full", None)):
        walls, last = [], None
        for _ in range(a.repeat if label == "full" else 1):
            cmd = [sys.executable, __file__, "--child", path] + ([] if legs is None else ["--legs", str(legs)])
            r = subprocess.run(cmd, capture_output=True, text=True, check=True)
            last = json.loads(r.stdout)
            walls.append(last["wall_s"])
        last["wall_s_median"] = statistics.median(walls)
        runs[label] = last
    full = runs["full"]
    scaling = [{"part": k, "legs": r["legs"], "map_area_m2": r["map_extent_m"][0] * r["map_extent_m"][1],
                "points": r["points"], "wall_s": r["wall_s_median"], "peak_rss_mb": r["peak_rss_mb"],
                "seconds": r["seconds"]} for k, r in runs.items()]
    emit("mapping", {"session": path, "frames": full["frames"], "legs": full["legs"], "points": full["points"],
                     "table1": full["table1"], "navigation_correction": full["navigation_correction"],
                     "recognition": full["recognition"], "registration": full["registration"],
                     "icp_backends": icp_backends(path, a.repeat), "world_model": full["world_model"],
                     "scaling": scaling, "goals": full["goals"], "paper": full["paper"]})


if __name__ == "__main__":
    main()
