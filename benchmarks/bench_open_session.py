"""Opening a 100,000-frame dive (target < 2 s, memory independent of length) and random frame reads.

    .venv/bin/python benchmarks/bench_open_session.py [--frames 100000]
The session is built once in /tmp (small 64 x 128 frames; opening cost does not depend on frame size).
"""

import argparse
import os
import resource
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _util import emit  # noqa: E402

from sonardesk.core.session import Session  # noqa: E402
from sonardesk.core.sonar import PolarFrame, SonarSpec  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--frames", type=int, default=100_000)
args = ap.parse_args()
path = f"/tmp/sonardesk-bench-{args.frames}.sonardesk"
if not os.path.exists(path):
    spec = SonarSpec("bench", n_beams=64, n_bins=128)
    s = Session.create(path + ".tmp", spec)
    rng = np.random.default_rng(0)
    base = rng.integers(0, 255, (128, 64)).astype(np.uint8)
    t0 = time.perf_counter()
    for start in range(0, args.frames, 2000):
        s.append_frames(PolarFrame(np.roll(base, i, 0), spec.bearings(), spec.ranges(), i * 50_000_000, spec)
                        for i in range(start, min(start + 2000, args.frames)))
    write_s = time.perf_counter() - t0
    s.close()
    os.replace(path + ".tmp", path)
    print(f"built {path} in {write_s:.1f} s ({args.frames / write_s:.0f} frames/s append)", file=sys.stderr)

CHILD = """
import sys, time, resource
t0 = time.perf_counter()
from sonardesk.core.session import Session
t_imp = time.perf_counter()
s = Session.open(sys.argv[1])
n = len(s); ts = s.frames.timestamps; f = s.frames[n // 2]; nav = s.nav
t1 = time.perf_counter()
import random
r = random.Random(0)
t2 = time.perf_counter()
for _ in range(200):
    s.frames[r.randrange(n)]
t3 = time.perf_counter()
print(t1 - t_imp, (t3 - t2) / 200 * 1e3, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
"""
opens, reads, rss = [], [], []
for _ in range(5):
    out = subprocess.run([sys.executable, "-c", CHILD, path], capture_output=True, text=True, check=True).stdout.split()
    opens.append(float(out[0]))
    reads.append(float(out[1]))
    rss.append(float(out[2]))
emit("open_session", {"frames": args.frames, "file_mb": round(os.path.getsize(path) / 1e6, 1),
                      "open_s_median": round(float(np.median(opens)), 3), "random_read_ms_median": round(float(np.median(reads)), 3),
                      "peak_rss_mb_median": round(float(np.median(rss)), 1), "runs": len(opens)})
