"""Following a ROS 2 bag while it is written: from the writer's write (and, for sqlite3, commit, as
rosbag2 commits) to the ping committed in the session, for 20 Hz Gemini-size pings (512 x 1500 uint16),
sqlite3 and MCAP storage. Prints p50/p99 in ms.

    .venv/bin/python benchmarks/bench_bag_follow.py [--pings 100]
"""

import argparse
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(__file__))
import numpy as np  # noqa: E402
from _util import emit  # noqa: E402
from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: E402

from sonardesk.core.io.ros_encode import cdr, projected_sonar_image  # noqa: E402
from sonardesk.core.io.ros_types import PSI, typestore  # noqa: E402
from sonardesk.core.live.dive import LiveDive, new_live_session  # noqa: E402
from sonardesk.core.sonar.frame import PolarFrame, SonarSpec  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--pings", type=int, default=100)
args = ap.parse_args()
rng = np.random.default_rng(0)
spec = SonarSpec(n_beams=512, n_bins=1500)
f = PolarFrame(rng.integers(0, 4000, (1500, 512), dtype=np.uint16), np.linspace(-1, 1, 512), np.linspace(0.5, 60, 1500),
               0, spec)
ts = typestore(True)
out = {}
for storage, plugin in (("sqlite3", StoragePlugin.SQLITE3), ("mcap", StoragePlugin.MCAP)):
    d = tempfile.mkdtemp(prefix="bench-follow-")
    s = new_live_session(os.path.join(d, "s.sonardesk"))
    lat = []
    with Writer(os.path.join(d, "bag"), version=9, storage_plugin=plugin) as w:
        c = w.add_connection("/sonar/image", PSI, typestore=ts)
        if storage == "sqlite3":
            w.storage.conn.commit()
        dive = LiveDive(s, os.path.join(d, "bag"))
        for i in range(args.pings):
            t0 = time.perf_counter()
            w.write(c, time.time_ns(), cdr(projected_sonar_image(f, spec, t_ns=time.time_ns()), PSI))
            if storage == "sqlite3":
                w.storage.conn.commit()
            while len(s) < i + 1 and time.perf_counter() - t0 < 5:
                time.sleep(0.001)
            lat.append((time.perf_counter() - t0) * 1e3)
            time.sleep(max(0.0, 0.05 - (time.perf_counter() - t0)))          # 20 Hz
        dive.close()
    out[storage] = {"pings": len(s), "write_to_recorded_ms_p50": round(float(np.percentile(lat, 50)), 1),
                    "p99": round(float(np.percentile(lat, 99)), 1)}
    s.close()
emit("bag_follow", {"frames": "512 x 1500 uint16 at 20 Hz", **out})
