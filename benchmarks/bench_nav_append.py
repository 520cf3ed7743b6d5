"""Extending the navigation track in memory as a live dive records it (JSON): the old way (a new
NavTrack from concatenated arrays, O(n) a ping) against NavTrack.appended (amortised O(1)), per ping,
at the track length of an hour at 20 Hz with a 6 x 6 covariance per sample.

    .venv/bin/python benchmarks/bench_nav_append.py [--samples 72000] [--pings 200]
"""

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
import numpy as np  # noqa: E402
from _util import emit  # noqa: E402

from sonardesk.core.sonar.nav import NavTrack  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--samples", type=int, default=72000)
ap.add_argument("--pings", type=int, default=200)
a = ap.parse_args()
n0, k = a.samples, a.pings
rng = np.random.default_rng(0)
t = np.arange(n0 + k, dtype=np.int64) * 50_000_000
xyz, rpy, cov = rng.normal(size=(n0 + k, 3)), rng.normal(size=(n0 + k, 3)), rng.normal(size=(n0 + k, 6, 6))
base = NavTrack(t[:n0], xyz[:n0], rpy[:n0], cov[:n0])


def concatenated(tr, i):
    s = slice(i, i + 1)
    return NavTrack(np.concatenate([tr.t_ns, t[s]]), np.concatenate([tr.xyz, xyz[s]]), np.concatenate([tr.rpy, rpy[s]]),
                    np.concatenate([tr.cov, cov[s]]))


def appended(tr, i):
    s = slice(i, i + 1)
    return tr.appended(t[s], xyz[s], rpy[s], cov[s])


out = {"samples": n0, "pings": k}
for name, f in (("concatenate_ms", concatenated), ("appended_ms", appended)):
    tr, ts = base, []
    for i in range(n0, n0 + k):
        t0 = time.perf_counter()
        tr = f(tr, i)
        ts.append((time.perf_counter() - t0) * 1e3)
    out[name] = {"median": round(float(np.median(ts)), 4), "p99": round(float(np.percentile(ts, 99)), 4)}
emit("nav_append", out)
