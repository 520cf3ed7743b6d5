"""Segmentation + description of a 768-beam x 1500-bin frame (target <= 20 ms on one core), classifying its
segments (target <= 2 ms), and the ARACATI 2014 evaluation (Tables 6-7 protocol, ten 65/35 splits).

    .venv/bin/python benchmarks/bench_segments.py [--splits 10] [--no-aracati]
"""

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
import cv2  # noqa: E402
import numpy as np  # noqa: E402
from _util import emit, median_ms  # noqa: E402

from sonardesk.core.segments.classifier import ClassifierConfig, SegmentClassifier  # noqa: E402
from sonardesk.core.segments.features import describe_all, feature_matrix  # noqa: E402
from sonardesk.core.segments.params import PRESETS  # noqa: E402
from sonardesk.core.segments.segmenter import PeakSegmenter  # noqa: E402
from sonardesk.core.sim.acoustics import SonarSimulator  # noqa: E402
from sonardesk.core.sim.scenarios import scenario  # noqa: E402
from sonardesk.core.sonar import PolarFrame  # noqa: E402
from sonardesk.core.sonar.nav import Pose  # noqa: E402
from sonardesk.core.sonar.presets import preset  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--splits", type=int, default=10)
ap.add_argument("--no-aracati", action="store_true")
ap.add_argument("--no-tables", action="store_true", help="time classification only (skip the Tables 6-7 runs)")
ap.add_argument("--times", type=float, nargs="+", default=[2.0, 8.0, 14.0, 20.0, 26.0])
args = ap.parse_args()
cv2.setNumThreads(1)

sc = scenario("marina")
spec = preset("p900-130", max_range=30.0)          # native 768 x 1500
scene, traj = sc.build(np.random.default_rng(0))
sim = SonarSimulator(scene, spec, sc.mounting, sc.params, seed=1)
seg = PeakSegmenter(PRESETS["BlueView P900-130 (simulated)"])
per_frame = []
for t in args.times:                                 # several pings of the dive: the cost depends on the scene
    xyz, rpy = traj.sample(np.array([t]))
    img, _ = sim.render(t, Pose(0, tuple(xyz[0]), tuple(rpy[0])))
    frame = PolarFrame(img, sim.bearings, sim.ranges, 0, spec)
    segs = seg(img)
    per_frame.append({"t": t, "segments": len(segs), "peaks": int(seg.last_field.peak_points().size),
                      "peak_rounds": seg.last_field.rounds,
                      "segment_ms": median_ms(lambda: seg(img), repeat=25),
                      "describe_ms": median_ms(lambda: describe_all(frame, segs), repeat=25),
                      "segment_and_describe_ms": median_ms(lambda: describe_all(frame, seg(img)), repeat=25)})
    print(t, per_frame[-1]["segments"], per_frame[-1]["segment_and_describe_ms"]["median_ms"], file=sys.stderr, flush=True)
res = {"frame": list(img.shape), "target_segment_and_describe_ms": 20.0, "frames": per_frame,
       "segment_and_describe_median_ms_over_frames": float(np.median(
           [f["segment_and_describe_ms"]["median_ms"] for f in per_frame])),
       "segment_and_describe_worst_frame_ms": max(f["segment_and_describe_ms"]["median_ms"] for f in per_frame)}
feats = describe_all(frame, segs)
if not args.no_aracati:
    from sonardesk.core.io.aracati import read_aracati
    from sonardesk.core.segments.evaluate import evaluate
    here = os.path.dirname(os.path.abspath(__file__))
    a = read_aracati(os.path.join(here, "..", "..", "shared", "data", "aracati2014-segments")).labelled()
    F, y = a.features(), a.class_names()
    cfg = ClassifierConfig.named("best", 10)
    m = SegmentClassifier.train(feature_matrix(F, list(cfg.features)), y, cfg)
    X = feature_matrix(feats, list(cfg.features))
    res["classify_segments_of_frame_ms"] = median_ms(lambda: m.predict(X), repeat=50)
    res["classify_with_confidence_ms"] = median_ms(lambda: m.predict_with_confidence(X), repeat=50)
    tables = {}
    for name in () if args.no_tables else ("2d", "10d", "best"):
        for k in ((2, 5, 10) if name != "best" else (10,)):
            t0 = time.perf_counter()
            r = evaluate(F, y, ClassifierConfig.named(name, k), splits=args.splits)
            tables[f"{name}_k{k}"] = {"hit_rate": {c: [round(v["mean"] * 100, 1), round(v["std"] * 100, 1)]
                                                   for c, v in r["hit_rate"].items()},
                                      "overfitting_test": {c: round(v * 100, 1) for c, v in r["overfitting_test"].items()
                                                           if c not in ("gamma", "C")},
                                      "median_gamma": float(np.median([p["gamma"] for p in r["params"]])),
                                      "median_C": float(np.median([p["C"] for p in r["params"]])),
                                      "seconds": round(time.perf_counter() - t0, 1)}
            print(name, k, tables[f"{name}_k{k}"]["hit_rate"]["all"], file=sys.stderr, flush=True)
    res["aracati"] = {"splits": args.splits, "test_size": 0.35, "paper": {"2d_best": 86.6, "10d_best": 86.1},
                      "results": tables}
emit("segments", res)
