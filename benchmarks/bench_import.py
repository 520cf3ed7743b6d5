"""Import throughput of a ROS 2 ProjectedSonarImage bag (512 beams x 1000 bins, uint16) and the peak memory
of importing a log larger than 2 GB (made here, in /tmp, and removed afterwards).

    .venv/bin/python benchmarks/bench_import.py [--frames 300] [--big-gb 2.1] [--no-big]
"""

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
import numpy as np  # noqa: E402
from _util import emit  # noqa: E402
from rosbag_helpers import BagWriter, psi_msg  # noqa: E402

from sonardesk.core.io.ros_types import PSI  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--frames", type=int, default=300)
ap.add_argument("--big-gb", type=float, default=2.1)
ap.add_argument("--no-big", action="store_true")
args = ap.parse_args()


def make_bag(path, n):
    rng = np.random.default_rng(0)
    base = rng.gamma(1.0, 900.0, (1000, 512)).astype(np.uint16)
    b = np.linspace(-1.1, 1.1, 512)
    r = 0.5 + 0.03 * np.arange(1000)
    with BagWriter(path) as bw:
        for i in range(n):
            t = 1_700_000_000_000_000_000 + i * 50_000_000
            bw.write("/sonar", PSI, t, psi_msg(bw.ts, t, np.roll(base, i, 0), b, r))


CHILD = """
import sys, time, resource
from sonardesk.core.io import import_bag
t0 = time.perf_counter()
rep = import_bag(sys.argv[1], sys.argv[2], reference=sys.argv[3] == '1')
dt = time.perf_counter() - t0
print(rep['frames'], dt, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
"""


def run_import(bag, out, reference=False):
    o = subprocess.run([sys.executable, "-c", CHILD, bag, out, "1" if reference else "0"], capture_output=True, text=True,
                       check=True).stdout.split()
    return int(o[0]), float(o[1]), float(o[2])


res = {"frame": [1000, 512], "dtype": "uint16"}
with tempfile.TemporaryDirectory(dir="/tmp") as d:
    bag = os.path.join(d, "bag")
    make_bag(bag, args.frames)
    mb = sum(os.path.getsize(os.path.join(bag, f)) for f in os.listdir(bag)) / 1e6
    runs = []
    for k in range(3):
        n, dt, rss = run_import(bag, os.path.join(d, f"s{k}.sonardesk"))
        runs.append(dt)
    dt = float(np.median(runs))
    res["throughput"] = {"frames": n, "bag_mb": round(mb, 1), "median_s": round(dt, 2), "frames_per_s": round(n / dt, 1),
                         "mb_per_s": round(mb / dt, 1), "runs": len(runs)}
    shutil.rmtree(bag)
    if not args.no_big:
        n_big = int(args.big_gb * 1e9 / (1000 * 512 * 2)) + 1
        big = os.path.join(d, "big")
        make_bag(big, n_big)
        gb = sum(os.path.getsize(os.path.join(big, f)) for f in os.listdir(big)) / 1e9
        n, dt, rss = run_import(big, os.path.join(d, "big.sonardesk"))
        os.remove(os.path.join(d, "big.sonardesk"))
        n2, dt2, rss2 = run_import(big, os.path.join(d, "bigref.sonardesk"), reference=True)
        res["big_log"] = {"bag_gb": round(gb, 2), "frames": n, "copy": {"s": round(dt, 1), "peak_rss_mb": round(rss, 1)},
                          "reference_in_place": {"s": round(dt2, 1), "peak_rss_mb": round(rss2, 1)}}
emit("import", res)
