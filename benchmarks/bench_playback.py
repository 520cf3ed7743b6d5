"""Playback in the window: per-frame cost (fetch + remap + upload + overlays + paint) at 1.5 megapixels,
frames shown per second at 1x, and the highest speed at which no frame is skipped.

    xvfb-run -a -s "-screen 0 1920x1200x24" .venv/bin/python benchmarks/bench_playback.py [--live]

The Segments panel's live overlay is off unless --live (its own cost: bench_live_segments.py).
"""

import os
import sys
import tempfile
import time

os.environ.setdefault("QT_API", "pyside6")
sys.path.insert(0, os.path.dirname(__file__))
import numpy as np  # noqa: E402
from _util import emit, wait_while  # noqa: E402
from PySide6 import QtCore, QtWidgets  # noqa: E402

from sonardesk.core.session import Session  # noqa: E402
from sonardesk.core.sonar import PolarFrame  # noqa: E402
from sonardesk.core.sonar.presets import preset  # noqa: E402

LIVE = "--live" in sys.argv
app = QtWidgets.QApplication([a for a in sys.argv if a != "--live"])
import cv2  # noqa: E402
if os.environ.get("CV_THREADS"):
    cv2.setNumThreads(int(os.environ["CV_THREADS"]))
from sonardesk.app.main_window import MainWindow  # noqa: E402

N = 400
with tempfile.TemporaryDirectory() as d:
    spec = preset("gemini-720i")   # 512 beams x 1500 bins, 20 Hz
    s = Session.create(os.path.join(d, "play.sonardesk"), spec)
    rng = np.random.default_rng(0)
    base = (rng.gamma(1.0, 800.0, (spec.n_bins, spec.n_beams))).astype(np.uint16)
    s.append_frames(PolarFrame(np.roll(base, 7 * i, axis=1), spec.bearings(), spec.ranges(),
                               1_000_000_000 + i * 50_000_000, spec) for i in range(N))
    s.close()
    qs = QtCore.QSettings(os.path.join(d, "s.ini"), QtCore.QSettings.IniFormat)
    w = MainWindow(qs, with_3d=False)
    w.resize(1900, 1150)
    w.segment_panel.live_box.setChecked(LIVE)
    w.show()
    w.set_session(Session.open(os.path.join(d, "play.sonardesk")))
    for _ in range(20):
        app.processEvents()
    v = w.sonar_view
    v._budget = 1_500_000
    v.geometry = None
    w.session.current_index = 1
    app.processEvents()
    g = v.geometry
    def frame_costs(gap_s: float, start: int) -> list[float]:
        """GUI-thread time of showing frames in order, one every gap_s (as at 1x playback)."""
        costs = []
        for i in range(start, start + 100):
            t0 = time.perf_counter()
            w.session.current_index = i          # fetch + map + remap + upload + overlays
            app.processEvents()                  # Qt paints what changed (as the event loop does when playing)
            costs.append((time.perf_counter() - t0) * 1e3)
            while time.perf_counter() - t0 < gap_s:
                time.sleep(0.001)
        return sorted(costs)

    hits0 = v.prefetch_hits
    warm = frame_costs(0.05, 2)          # 20 Hz: the next frame is prepared off the GUI thread
    hits = v.prefetch_hits - hits0
    cold = frame_costs(0.0, 110)         # back to back: the prefetch rarely finishes, all work inline
    med = lambda c: round(c[len(c) // 2], 2)
    result = {"segments_live_overlay": LIVE, "fan_pixels": g.width * g.height, "frame": [spec.n_bins, spec.n_beams],
              "per_frame_ms_median_20hz": med(warm), "per_frame_ms_p90_20hz": round(warm[int(0.9 * len(warm))], 2),
              "prefetch_hits_20hz": hits, "per_frame_ms_median_back_to_back": med(cold)}
    speeds = {}
    for speed in (1.0, 2.0, 4.0, 8.0):
        w.session.current_index = 0
        w.timeline.speed_box.setCurrentIndex(w.timeline.speed_box.findData(speed))
        w.timeline.play()
        clock = w.timeline.clock
        t0 = time.perf_counter()
        wait_while(lambda: w.timeline.playing, 6.0)
        wall = time.perf_counter() - t0
        w.timeline.pause()
        speeds[f"{speed:g}x"] = {"shown": clock.shown, "skipped": clock.skipped, "wall_s": round(wall, 2),
                                 "shown_per_s": round(clock.shown / wall, 1)}
    result["playback"] = speeds
    result["max_speed_without_skips"] = max([float(k[:-1]) for k, x in speeds.items() if x["skipped"] == 0], default=0)
    # scrubbing a 100,000-frame dive (made by bench_open_session.py): random slider jumps
    big = "/tmp/sonardesk-bench-100000.sonardesk"
    if os.path.exists(big):
        import resource
        rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        w.set_session(Session.open(big))
        app.processEvents()
        r = np.random.default_rng(1)
        times = []
        for _ in range(200):
            t0 = time.perf_counter()
            w.timeline.slider.setValue(int(r.integers(0, 100_000)))
            app.processEvents()
            app.processEvents()
            times.append((time.perf_counter() - t0) * 1e3)
        times.sort()
        result["scrub_100k"] = {"jumps": 200, "ms_median": round(times[100], 2), "ms_p90": round(times[180], 2),
                                "peak_rss_mb_before": round(rss0, 1),
                                "peak_rss_mb_after": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)}
    w.close()
emit("playback", result)
