"""What storing a ping costs the recorder: lz4 on every ping (before) against the PingCodec (lz4 where it
saves 10 %, raw otherwise), on simulated Gemini pings (512 x 1500 uint16) and on real ARIS watertank
frames (../shared/data/watertank-fls). Median ms per ping, the stored size and the codec chosen.

    .venv/bin/python benchmarks/bench_ping_codec.py [--pings 40]
"""

import argparse
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(__file__))
import lz4.frame  # noqa: E402
import numpy as np  # noqa: E402
from _util import emit, median_ms  # noqa: E402

from sonardesk.core.session.ping_codec import PingCodec, decode  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--pings", type=int, default=40)
ap.add_argument("--data", default=os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data"))
args = ap.parse_args()


def figures(pings: list[np.ndarray]) -> dict:
    it = iter(range(10**9))
    codec = PingCodec()
    always = median_ms(lambda: lz4.frame.compress(pings[next(it) % len(pings)], compression_level=0), repeat=args.pings)
    chosen = [codec.encode(p) for p in pings]
    it = iter(range(10**9))
    codec = PingCodec()
    now = median_ms(lambda: bytes(codec.encode(pings[next(it) % len(pings)])[1]), repeat=args.pings)   # bytes: SQLite copies it
    raw_mb = float(np.median([p.nbytes for p in pings])) / 1e6
    lz4_mb = np.median([len(lz4.frame.compress(p, compression_level=0)) for p in pings]) / 1e6
    stored = [c for c, _ in chosen]
    blob = chosen[-1]
    read = median_ms(lambda: decode(blob[0], bytes(blob[1])), repeat=args.pings)
    return {"ping_mb": round(raw_mb, 3), "lz4_mb": round(float(lz4_mb), 3),
            "stored_mb": round(float(np.median([len(b) for _, b in ((c, bytes(b)) for c, b in chosen)])) / 1e6, 3),
            "codecs": {c: stored.count(c) for c in set(stored)},
            "lz4_every_ping_ms": always["median_ms"], "ping_codec_ms": now["median_ms"], "decode_ms": read["median_ms"]}


out = {}
from sonardesk.core.live.vehicle import scenario_session  # noqa: E402
from sonardesk.core.session import Session  # noqa: E402

s = Session.open(scenario_session("pool-x", 12, 512, 1500))
out["simulated_gemini_512x1500"] = figures([s.frames[i].intensity for i in range(len(s))])
s.close()
tank = os.path.join(args.data, "watertank-fls")
if os.path.isdir(tank):
    from sonardesk.core.io import import_folder  # noqa: E402
    path = os.path.join(tempfile.mkdtemp(prefix="bench-codec-"), "tank.sonardesk")
    import_folder(tank, path, limit=args.pings)
    s = Session.open(path)
    out["real_aris_watertank"] = figures([s.frames[i].intensity for i in range(len(s))])
    s.close()
emit("ping_codec", out)
