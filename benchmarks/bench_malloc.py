"""What glibc's malloc settings cost per ping: making ten Gemini-size arrays afresh (a 1.5 MB uint16 copy
and its 3 MB float32), as the live path does, under glibc's dynamic thresholds (what the product's default,
SONARDESK_MALLOC=trim, keeps) and under fixed ones (SONARDESK_MALLOC=fixed, `core/process_memory.py`).
Each setting runs in a process of its own (mallopt is per process).

    .venv/bin/python benchmarks/bench_malloc.py [--repeat 300]
"""

import argparse
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(__file__))
from _util import emit  # noqa: E402

CHILD = r"""
import json, os, sys, time
import numpy as np
import sonardesk.core.process_memory as pm
mmap_b, trim_b, repeat = (int(v) for v in sys.argv[1:4])
fixed = False
if mmap_b:
    pm.MMAP_THRESHOLD_BYTES, pm.TRIM_THRESHOLD_BYTES = mmap_b, trim_b
    fixed = pm.fix_malloc_thresholds()
src = np.ones((1500, 512), np.uint16)
t = []
for _ in range(repeat):
    t0 = time.perf_counter()
    for _ in range(10):
        a = src.copy(); b = a.astype(np.float32); del a, b
    t.append(time.perf_counter() - t0)
print(json.dumps({"fixed": fixed, "ms_per_ten": 1000 * float(np.median(t))}))
"""

ap = argparse.ArgumentParser()
ap.add_argument("--repeat", type=int, default=300)
args = ap.parse_args()
settings = {"glibc dynamic (SONARDESK_MALLOC=trim, the default, and system)": (0, 0),
            "fixed mmap 128 KB, trim 1 MB (SONARDESK_MALLOC=fixed)": (128 * 1024, 1024 * 1024),
            "fixed mmap 4 MB, trim 64 MB": (4 * 1024 * 1024, 64 * 1024 * 1024)}
out = {}
for name, (m, t) in settings.items():
    r = subprocess.run([sys.executable, "-c", CHILD, str(m), str(t), str(args.repeat)], capture_output=True,
                       text=True, check=True, env={**os.environ, "SONARDESK_MALLOC": "system"})
    res = json.loads(r.stdout.strip().splitlines()[-1])
    out[name] = {"median_ms_per_ten_arrays": round(res["ms_per_ten"], 2), "applied": res["fixed"] if m else None}
emit("malloc_thresholds", {"arrays": "ten x (1500 x 512 uint16 copy + its float32)", "repeat": args.repeat, **out})
