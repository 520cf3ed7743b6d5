"""Fan remap of a 512-beam x 1500-bin frame to a 1.5-megapixel fan image on one core (target <= 5 ms).

    .venv/bin/python benchmarks/bench_remap.py
"""

import os
import sys
import time

import cv2
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _util import emit, median_ms  # noqa: E402

from sonardesk.core.sonar.geometry import FanGeometry  # noqa: E402

cv2.setNumThreads(1)
b = np.linspace(-np.radians(60), np.radians(60), 512)
r = np.linspace(0.5, 40.0, 1500)
t0 = time.perf_counter()
g = FanGeometry.fit(b, r, 1_500_000)
g.maps()
build_ms = (time.perf_counter() - t0) * 1e3
rng = np.random.default_rng(0)
out = {"frame": "1500 bins x 512 beams", "fan_pixels": g.width * g.height, "fan_size": [g.width, g.height],
       "lut_build_ms": round(build_ms, 1), "threads": 1}
for dt in (np.uint8, np.uint16, np.float32):
    polar = (rng.random((1500, 512)) * 200).astype(dt)
    out[np.dtype(dt).name] = median_ms(lambda: g.remap(polar), repeat=100)
emit("fan_remap", out)
