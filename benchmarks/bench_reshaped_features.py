"""How far a reshaped segment's shape features move when it loses the gaps it was grown across (its
bridge): the defect split, join and brush had before stop 45, when their drawn segments were stored
with bridge 0. For the peak rule's segments of real watertank frames, the relative difference between
the 10D shape features described with the segment's own bridge (as the segmenter does, and as the
drawn segments now do) and without it (their largest 8-connected scrap), per feature.

    .venv/bin/python benchmarks/bench_reshaped_features.py [--every 15] [--frames 600]
"""

import argparse
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(__file__))
import numpy as np  # noqa: E402
from _util import emit  # noqa: E402

from sonardesk.core.io import import_folder  # noqa: E402
from sonardesk.core.segments.features import describe_all  # noqa: E402
from sonardesk.core.segments.pipeline import ensure_frame_segments  # noqa: E402
from sonardesk.core.segments.segmenter import Segment  # noqa: E402
from sonardesk.core.session import Session  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--every", type=int, default=15, help="segment every Nth frame")
ap.add_argument("--frames", type=int, default=600)
args = ap.parse_args()

data = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data", "watertank-fls")
KEYS = ("area", "perimeter", "hull_area", "convexity")
with tempfile.TemporaryDirectory() as d:
    path = os.path.join(d, "wt.sonardesk")
    import_folder(data, path, limit=args.frames)
    rel: dict[str, list[float]] = {k: [] for k in KEYS}
    n = bridged = 0
    with Session.open(path) as s:
        for i in range(0, len(s), args.every):
            f = s.frames[i]
            for g in ensure_frame_segments(s, i):
                n += 1
                if int(g.features.get("bridge", 0)) == 0:
                    continue
                bridged += 1
                b, m = (np.asarray(v, np.int32) for v in g.pixels())
                scrap = describe_all(f, [Segment(b, m, (int(b[0]), int(m[0])), 0.0, 0)])[0]
                for k in KEYS:
                    rel[k].append(abs(scrap[k] - g.features[k]) / max(abs(g.features[k]), 1e-12))
emit("reshaped_features", {
    "frames": len(range(0, args.frames, args.every)), "segments": n, "bridged": bridged,
    "relative_difference": {k: {"median": round(float(np.median(v)), 4), "p90": round(float(np.percentile(v, 90)), 4)}
                            for k, v in rel.items() if v}})
