"""Frame scoring speed (target <= 5 ms a frame on 2 CPU threads; the paper: 18.1 ms) for batch 1 and batched
offline scoring, and the live pipeline's latency (frame arrives -> score shown) at 20 Hz.

    .venv/bin/python benchmarks/bench_informative.py
"""

import os
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
import numpy as np  # noqa: E402
import torch  # noqa: E402
from _util import emit, median_ms  # noqa: E402

from sonardesk.core.informative.data import prepare, prepare_many  # noqa: E402
from sonardesk.core.informative.live import LiveScorer  # noqa: E402
from sonardesk.core.informative.networks import build  # noqa: E402
from sonardesk.core.informative.scoring import FrameScorer, default_weights_path  # noqa: E402

torch.set_num_threads(2)
rng = np.random.default_rng(0)
frame = rng.gamma(1.0, 900.0, (1500, 512)).astype(np.uint16)     # a Gemini 720i frame at native size
res = {"threads": 2, "input": "polar resized to 96x96", "frame": list(frame.shape)}
res["prepare_ms"] = median_ms(lambda: prepare(frame), repeat=50)
for name in ("atrous", "kim2", "cnn3", "combined", "multirate"):
    m = build(name).eval()
    x1 = torch.from_numpy(prepare(frame)[None, None])
    xb = torch.from_numpy(np.repeat(prepare(frame)[None, None], 64, 0))
    with torch.no_grad():
        b1 = median_ms(lambda: m(x1), repeat=100)
        bb = median_ms(lambda: m(xb), repeat=10)
    res[name] = {"batch1_ms": b1["median_ms"], "batch1_fps": round(1000 / b1["median_ms"], 1),
                 "batch64_ms_per_frame": round(bb["median_ms"] / 64, 3), "batch64_fps": round(64000 / bb["median_ms"], 1),
                 "parameters": sum(p.numel() for p in m.parameters())}
sc = FrameScorer.load(default_weights_path()) if default_weights_path().exists() else FrameScorer(build("atrous").eval())
res["end_to_end_one_frame_ms"] = median_ms(lambda: sc.score_one(frame), repeat=50)
frames = [np.roll(frame, 13 * i, axis=1) for i in range(8)]
res["batched_prepare_and_score_ms_per_frame"] = round(median_ms(lambda: sc.score_frames(frames), repeat=10)["median_ms"] / 8, 3)
# live: frames arrive at 20 Hz for 15 s; the scorer runs on its own thread with a queue of 2
shown = []
live = LiveScorer(sc.score_one, lambda i, s, lat: shown.append(lat), maxsize=2)
t0 = time.perf_counter()
for i in range(300):
    while time.perf_counter() < t0 + i * 0.05:
        time.sleep(0.0005)
    live.offer(i, frames[i % 8])
time.sleep(0.3)
live.stop()
res["live_20hz"] = {"frames": 300, **live.stats()}
emit("informative", res)
