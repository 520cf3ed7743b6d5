"""The live overlay during 20 Hz playback: every shown frame of a 768-beam x 1500-bin P900 dive is
segmented, described and classified off the GUI thread while the window plays at 1x. Prints how many
shown frames got their classes drawn, the latency from shown to drawn, the work per frame, and whether
playback itself still keeps its rate (skipped frames) with and without the live overlay.

    xvfb-run -a -s "-screen 0 1920x1200x24" .venv/bin/python benchmarks/bench_live_segments.py [--sim 24 --play 200]
        [--priority background|shared] [--hog N]

--hog N runs N processes that spin on a core each while the dive plays (another program keeping the
machine busy); --priority is File > Live work priority (core/live/priority.py).
"""

import argparse
import os
import resource
import sys
import tempfile
import time

os.environ.setdefault("QT_API", "pyside6")
sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
import numpy as np  # noqa: E402
from _util import emit, wait_while  # noqa: E402
from PySide6 import QtCore, QtWidgets  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--sim", type=int, default=24, help="pings simulated at native size")
ap.add_argument("--play", type=int, default=200, help="frames played (the simulated ones repeated)")
ap.add_argument("--priority", default="background", help="the live children's: background or shared")
ap.add_argument("--hog", type=int, default=0, help="processes spinning on a core each while the dive plays")
args = ap.parse_args()
app = QtWidgets.QApplication(sys.argv)

from sonardesk.app.main_window import MainWindow  # noqa: E402
from sonardesk.core.live.priority import set_live_priority  # noqa: E402
from sonardesk.core.segments.classifier import ClassifierConfig, SegmentClassifier  # noqa: E402
from sonardesk.core.segments.pipeline import (labelled_training_set, latest_model, params_for_session,  # noqa: E402
                                              save_model, set_params)
from sonardesk.core.session import Session  # noqa: E402
from sonardesk.core.sim import simulate  # noqa: E402
from sonardesk.core.sonar import PolarFrame  # noqa: E402
from test_segment_live import label_from_truth  # noqa: E402


def play(w, label):
    p = w.segment_panel
    results, shown_at = [], []
    p._live_ready.connect(results.append)
    on_frame = lambda i: shown_at.append((i, time.perf_counter()))   # noqa: E731
    w.session.events.current_frame.connect(on_frame)
    w.session.current_index = 0
    for _ in range(30):
        app.processEvents()
    w.timeline.play()
    clock = w.timeline.clock
    r0 = resource.getrusage(resource.RUSAGE_SELF)
    t0 = time.perf_counter()
    wait_while(lambda: w.timeline.playing, 60)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    w.timeline.pause()
    p._live_ready.disconnect(results.append)
    w.session.events.current_frame.disconnect(on_frame)
    gaps = [(a[0], round((b[1] - a[1]) * 1e3)) for a, b in zip(shown_at, shown_at[1:]) if b[0] - a[0] > 1]
    out = {"shown": clock.shown, "skipped": clock.skipped, "wall_s": round(wall, 2),
           "shown_per_s": round(clock.shown / wall, 1),
           "app_cpu_cores_busy": round((r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime) / wall, 2),
           "skips_after_frame": [g[0] for g in gaps]}
    if results:
        lat = np.array([r.latency_ms for r in results])
        work = np.array([r.compute_ms for r in results])
        drawn = {r.frame_idx for r in results} & {i for i, _ in shown_at}
        out.update({"live_results": len(results), "frames_with_classes_drawn_pct": round(100 * len(drawn) / len(shown_at), 1),
                    "latency_ms_p50": round(float(np.median(lat)), 1), "latency_ms_p99": round(float(np.percentile(lat, 99)), 1),
                    "work_ms_p50": round(float(np.median(work)), 1), "work_ms_p99": round(float(np.percentile(work, 99)), 1),
                    "work_cpu_ms_p50": round(float(np.median([r.cpu_ms for r in results])), 1),
                    "gui_thread_ms_per_result_p50": round(float(np.median([r.extra.get("gui_ms", 0) for r in results])), 2),
                    "gui_thread_ms_per_result_p99": round(float(np.percentile([r.extra.get("gui_ms", 0) for r in results], 99)), 2),
                    "segments_per_frame_median": float(np.median([len(r.segments) for r in results])),
                    "dropped_by_worker": p.live.dropped if p.live else None})
    print(label, out, file=sys.stderr, flush=True)
    if p.live is not None:
        print("live process", p.live.ready.is_set(), p.live.failed, p.live.errors[:3], p.live.alive, p.live.stats(), file=sys.stderr)
    return out


def spin() -> None:
    while True:
        pass


priority = set_live_priority(args.priority)
with tempfile.TemporaryDirectory() as d:
    path = os.path.join(d, "marina.sonardesk")
    t0 = time.perf_counter()
    s = simulate("marina", path, seed=3, frames=args.sim, beams=768, bins=1500)
    sim_s = time.perf_counter() - t0
    n_labels = label_from_truth(s, range(0, args.sim, 2))
    cfg = ClassifierConfig.named("best", 3)
    X, y, _ = labelled_training_set(s, list(cfg.features))
    save_model(s, SegmentClassifier.train(X, y, cfg), "bench")
    # the dive re-timed to the P900's 20 Hz and repeated to --play frames, in a session of its own
    params, model_json = params_for_session(s), latest_model(s)
    src = [s.frames[i] for i in range(args.sim)]
    spec = s.spec
    s.close()
    path = os.path.join(d, "play.sonardesk")
    s = Session.create(path, spec)
    period = 50_000_000
    s.append_frames(PolarFrame(src[k % args.sim].intensity, src[0].bearings, src[0].ranges, 1_000_000_000 + k * period,
                               spec) for k in range(args.play))
    set_params(s, params)
    save_model(s, model_json, "bench")
    s.close()
    w = MainWindow(QtCore.QSettings(os.path.join(d, "s.ini"), QtCore.QSettings.IniFormat), with_3d=False)
    w.resize(1900, 1150)
    w.show()
    w.set_session(Session.open(path))
    w.docks["Segments"].show()
    w.docks["Segments"].raise_()
    for _ in range(50):
        app.processEvents()
    p = w.segment_panel
    t_ready = time.perf_counter()
    while p.live is None or not p.live.ready.is_set():      # the live child process has started
        app.processEvents(QtCore.QEventLoop.AllEvents, 50)
        time.sleep(0.01)
        if time.perf_counter() - t_ready > 60:
            raise SystemExit("the live classifier process did not start")
    child_start_s = time.perf_counter() - t_ready
    import multiprocessing as mp
    hogs = [mp.get_context("spawn").Process(target=spin, daemon=True) for _ in range(args.hog)]
    for h in hogs:
        h.start()
    time.sleep(1.0 if hogs else 0.0)
    try:
        with_live = play(w, "with live overlay")
        p.live_box.setChecked(False)
        without = play(w, "without live overlay")
    finally:
        for h in hogs:
            h.kill()
    w.close()
emit("live_segments", {"priority": priority.value, "hog_processes": args.hog, "frame": [1500, 768], "ping_rate_hz": round(1e9 / period, 1), "simulated_pings": args.sim,
                       "simulate_s": round(sim_s, 1), "training_labels": n_labels,
                       "live_process_start_s": round(child_start_s, 2), "playback_without_live": without,
                       "playback_with_live": with_live})
