"""The naming CNN ensemble on one core: its members one after another (as before) against the merged
network (core/segments/ensemble_merge.py), on a frame's segments (3 by default, the watertank median),
the same trained members, the same inputs (JSON, medians).

    .venv/bin/python benchmarks/bench_ensemble_naming.py [--members 3] [--segments 3] [--width 16] [--native 64]
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
import numpy as np  # noqa: E402
import torch  # noqa: E402
from _util import emit, median_ms  # noqa: E402

from sonardesk.core.segments.cnn import CNNConfig, _example, _logits, _net, in_channels  # noqa: E402
from sonardesk.core.segments.ensemble_merge import merged_ensemble  # noqa: E402
from sonardesk.core.segments.patches import PATCH  # noqa: E402
from sonardesk.core.segments.torch_infer import inference_copy  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--members", type=int, default=3)
ap.add_argument("--segments", type=int, default=3)
ap.add_argument("--repeat", type=int, default=300)
ap.add_argument("--width", type=int, default=CNNConfig().width, help="first convolution's channels (the product's by default)")
ap.add_argument("--native", type=int, default=CNNConfig().native, help="the native-scale view's window (0: none)")
a = ap.parse_args()
torch.set_num_threads(1)
torch.manual_seed(0)
cfg = CNNConfig(width=a.width, members=a.members, native=a.native)
n_s = 2 + len(cfg.features)
nets = [_net(cfg, n_s, 11).eval() for _ in range(a.members)]
rng = np.random.default_rng(0)
P = rng.random((a.segments, in_channels(cfg), PATCH, PATCH)).astype(np.float32) * 3
S = rng.normal(size=(a.segments, n_s)).astype(np.float32)
one_by_one = [inference_copy(n, _example(P, S)) for n in nets]
merged = [inference_copy(merged_ensemble(nets), _example(P, S))]
single = [one_by_one[0]]
diff = float(np.abs(_logits(one_by_one, P, S) - _logits(merged, P, S)).max())
emit("ensemble_naming", {
    "members": a.members, "segments": a.segments, "threads": 1, "width": a.width, "native": a.native,
    "one_network_ms": median_ms(lambda: _logits(single, P, S), a.repeat),
    "members_one_by_one_ms": median_ms(lambda: _logits(one_by_one, P, S), a.repeat),
    "merged_ms": median_ms(lambda: _logits(merged, P, S), a.repeat),
    "max_logit_difference": diff})
