"""Campaign batch processing on dask.distributed: segmenting and scoring a campaign of simulated sessions
with the plain single-process loop, then a LocalCluster of 1 and of 2 workers; frames per second, the
Dask overhead at 1 worker, resident memory per worker; and a worker killed (SIGKILL) mid-run: the run
completes with every frame's result present exactly once.

    .venv/bin/python benchmarks/bench_batch.py [--sessions 8] [--frames 500] [--repeat 3]

The campaign's sessions are made from one simulated marina dive (200 pings, 128 beams x 256 bins) whose
pings are appended again with later stamps up to --frames: the per-frame work is the real work."""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from _util import emit  # noqa: E402


def make_campaign(folder: Path, n_sessions: int, n_frames: int) -> list[str]:
    from dataclasses import replace

    from sonardesk.core.session import Session
    from sonardesk.core.sim import simulate
    base = folder / "base.sonardesk"
    simulate("marina", base, seed=11, frames=200, beams=128, bins=256).close()
    first = folder / "dive0.sonardesk"
    from sonardesk.core.segments.pipeline import params_for_session, set_params
    with Session.open(base) as b, Session.create(first, b.spec, b.mounting, name="campaign dive") as s:
        set_params(s, params_for_session(b))          # the marina sonar's segmentation parameters
        frames = [b.frames[i] for i in range(len(b))]
        dt = int(frames[-1].t_ns - frames[0].t_ns) + 50_000_000
        k = 0
        while len(s) < n_frames:
            batch = [replace(f, t_ns=f.t_ns + k * dt) for f in frames[:n_frames - len(s)]]
            s.frames.append(batch)
            k += 1
    out = [str(first)]
    for i in range(1, n_sessions):
        p = folder / f"dive{i}.sonardesk"
        shutil.copy(first, p)
        out.append(str(p))
    return out


def fresh(paths: list[str], folder: Path) -> list[str]:
    folder.mkdir(exist_ok=True)
    out = []
    for p in paths:
        q = folder / Path(p).name
        shutil.copy(p, q)
        out.append(str(q))
    return out


def warm(client, path: str) -> float:
    """Start-up a worker pays once (imports, torch, the weights, opening a session), outside the timings:
    a campaign runs for hours; this benchmark's runs last seconds."""
    from sonardesk.core.batch import tasks
    from sonardesk.core.segments.pipeline import params_for_session
    from sonardesk.core.session import Session
    with Session.open(path) as s:
        prm = params_for_session(s).to_dict()
    t0 = time.perf_counter()
    client.run(lambda: (tasks.score_range(path, 0, 2, None), tasks.segment_range(path, 0, 2, prm)))
    return time.perf_counter() - t0


def worker_rss_mb(client) -> list[float]:
    import psutil
    return sorted(v / 2**20 for v in client.run(lambda: psutil.Process().memory_info().rss).values())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sessions", type=int, default=8)
    ap.add_argument("--frames", type=int, default=500)
    ap.add_argument("--chunk", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=3, help="runs of each configuration (medians reported)")
    a = ap.parse_args()
    from sonardesk.core.batch import open_client, run
    from sonardesk.core.informative.scoring import FrameScorer
    from sonardesk.core.session import Session
    tmp = Path(tempfile.mkdtemp(prefix="bench-batch-"))
    try:
        campaign = make_campaign(tmp, a.sessions, a.frames)
        total = a.sessions * a.frames
        out: dict = {"sessions": a.sessions, "frames_per_session": a.frames, "frames": total, "chunk": a.chunk,
                     "cpu_count": os.cpu_count()}
        for job in ("segments", "scores"):
            res = {}
            from sonardesk.core.batch import tasks
            from sonardesk.core.segments.pipeline import params_for_session
            with Session.open(campaign[0]) as s0:                 # the loop warmed the same way as the workers
                prm = params_for_session(s0).to_dict()
            tasks.score_range(campaign[0], 0, 2, None), tasks.segment_range(campaign[0], 0, 2, prm)
            # the loop and each cluster run in turns (loop, Dask, loop, Dask, ...): this shared machine's
            # speed drifts by tens of per cent over a minute; the overhead is the median of paired ratios
            loop, ratios = [], {}
            for n in (1, 2):
                client = open_client(workers=n)
                try:
                    warm_s = warm(client, campaign[0])
                    secs, pairs = [], []
                    for k in range(a.repeat):
                        lp = run(job, fresh(campaign, tmp / f"{job}-loop{n}-{k}"), None, a.chunk).seconds
                        rep = run(job, fresh(campaign, tmp / f"{job}-dask{n}-{k}"), client, a.chunk)
                        assert all(r.done_now == a.frames for r in rep.sessions), rep.to_dict()
                        loop.append(lp)
                        secs.append(rep.seconds)
                        pairs.append(rep.seconds / lp)
                    med = statistics.median(secs)
                    ratios[n] = statistics.median(pairs)
                    res[f"dask_{n}_workers"] = {"seconds": med, "frames_per_s": total / med, "runs_s": secs,
                                                "paired_loop_s": loop[-a.repeat:], "paired_ratio": pairs,
                                                "worker_warm_up_s": warm_s, "worker_rss_mb": worker_rss_mb(client)}
                finally:
                    cl = client.cluster
                    client.close()
                    cl.close()
            res["single_process"] = {"seconds": statistics.median(loop), "frames_per_s": total / statistics.median(loop),
                                     "runs_s": loop}
            res["overhead_at_1_worker_pct"] = 100 * (ratios[1] - 1)
            res["speedup_2_workers"] = 1 / ratios[2]
            out[job] = res
        # memory per worker against the number of sessions (scores, 2 workers)
        mem = []
        for k in (2, a.sessions):
            client = open_client(workers=2)
            try:
                run("scores", fresh(campaign[:k], tmp / f"mem{k}"), client, a.chunk)
                mem.append({"sessions": k, "worker_rss_mb": worker_rss_mb(client)})
            finally:
                cl = client.cluster
                client.close()
                cl.close()
        out["memory_vs_sessions"] = mem
        # a worker killed mid-run
        client = open_client(workers=2)
        try:
            paths = fresh(campaign, tmp / "killed")
            pids = client.run(os.getpid)
            victim = sorted(pids.values())[0]
            timer = threading.Timer(3.0, lambda: os.kill(victim, signal.SIGKILL))
            timer.start()
            rep = run("scores", paths, client, a.chunk)
            timer.cancel()
            w = FrameScorer.load().weights
            counts = []
            for p in paths:
                with Session.open(p) as s:
                    counts.append(int(np.isfinite(s.scores(w)).sum()))
            out["killed_worker"] = {"killed_pid": victim, "seconds": rep.seconds,
                                    "every_frame_once": all(c == a.frames for c in counts),
                                    "scored": sum(counts), "failed_sessions": sum(r.status == "failed" for r in rep.sessions),
                                    "workers_after": len(client.scheduler_info()["workers"])}
        finally:
            cl = client.cluster
            client.close()
            cl.close()
        emit("batch", out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
