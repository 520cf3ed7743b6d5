"""A live dive on one machine, every live consumer on: a simulated vehicle (its own process) publishes
20 Hz Gemini pings of 512 beams x 1500 bins on Zenoh; the window records each ping, shows the newest,
scores it with the informative CNN (thread) and segments it (child process). Prints arrival-to-display
latency p50/p99, pings shown vs arrived, each consumer's drops, CPU use and resident memory over time.

    xvfb-run -a -s "-screen 0 1920x1200x24" .venv/bin/python benchmarks/bench_live.py [--seconds 60]
    (--seconds 3600 is the one-hour soak: memory at 5 min vs the end, VTK objects, display rate)
"""

import argparse
import gc
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time

os.environ.setdefault("QT_API", "pyside6")
sys.path.insert(0, os.path.dirname(__file__))
import numpy as np  # noqa: E402
from _util import emit, wait_while  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--seconds", type=float, default=40.0)
ap.add_argument("--rate", type=float, default=20.0)
ap.add_argument("--beams", type=int, default=512)
ap.add_argument("--bins", type=int, default=1500)
ap.add_argument("--render", type=int, default=12, help="pings rendered for the vehicle (looped)")
ap.add_argument("--with-3d", action="store_true", help="the 3D pane too (needs OpenGL)")
ap.add_argument("--every", type=float, default=10.0, help="seconds between samples of memory and display rate")
ap.add_argument("--count-objects", action="store_true", help="Python objects alive at each sample (slow: a leak hunt)")
ap.add_argument("--display-only", action="store_true", help="no scorer, no segment child: the display's own cost")
args = ap.parse_args()

import torch  # noqa: E402,F401  (before Qt, as the app does)
from PySide6 import QtCore, QtWidgets  # noqa: E402

app = QtWidgets.QApplication(sys.argv)
from sonardesk.app.main_window import MainWindow  # noqa: E402
from sonardesk.core.live.vehicle import scenario_session  # noqa: E402


def rss_mb(pid="self") -> float:
    with open(f"/proc/{pid}/status") as f:
        return next(int(l.split()[1]) for l in f if l.startswith("VmRSS")) / 1024


def cpu_s(pid) -> float:
    with open(f"/proc/{pid}/stat") as f:
        v = f.read().rsplit(")", 1)[1].split()
    return (int(v[11]) + int(v[12])) / os.sysconf("SC_CLK_TCK")


src = scenario_session("pool-x", args.render, args.beams, args.bins)
with socket.socket() as s_:
    s_.bind(("127.0.0.1", 0))
    port = s_.getsockname()[1]
ep = f"tcp/127.0.0.1:{port}"
tmp = tempfile.mkdtemp(prefix="bench-live-")
w = MainWindow(QtCore.QSettings(os.path.join(tmp, "s.ini"), QtCore.QSettings.IniFormat), with_3d=args.with_3d)
w.resize(1600, 1000)
w.show()
from sonardesk.core.sonar.presets import PRESETS  # noqa: E402
w.live.start(os.path.join(tmp, "dive.sonardesk"), ep, sonar=PRESETS["gemini-720i"])   # the pilot names the sonar
dive = w.live.dive
seg = None
if not args.display_only:
    # the product's own consumers: the queue's live scorer (Proposals: Start queue) and the Segments panel's
    # live classifier; both attach to the dive's pipeline when the first ping arrives
    w.proposal_panel.reset()
    w.docks["Segments"].show()
    w.docks["Segments"].raise_()
veh = subprocess.Popen([sys.executable, "-m", "sonardesk.app", "vehicle", str(src), "--rate", str(args.rate),
                        "--seconds", str(args.seconds + 15), "--publish", ep],
                       stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
wait_while(lambda: len(w.session) < 60, 60)            # warm-up: caches, first allocations
if not args.display_only:
    wait_while(lambda: w.segment_panel.live is None or not w.segment_panel.live.ready.is_set(), 60)
    seg = w.segment_panel.live
    wait_while(lambda: len(w.session) < 120, 60)
w.live.display_latency_ms.clear()
dive.commit_ms.clear()
n0, shown0 = dive.recorder.pings, w.live.shown
scorer = None if args.display_only else w.proposal_panel.live


def xvfb_pid() -> int | None:
    """The X server this window draws on (under xvfb-run: software rendering counts against the CPUs)."""
    disp = os.environ.get("DISPLAY", "").split(".")[0]
    for d in os.listdir("/proc"):
        try:
            cmd = open(f"/proc/{d}/cmdline", "rb").read().split(b"\0")
        except OSError:
            continue
        if cmd and os.path.basename(cmd[0]) == b"Xvfb" and disp.encode() in cmd:
            return int(d)
    return None


procs = {"window": os.getpid(), "vehicle": veh.pid, **({"segments child": seg._p.pid} if seg else {}),
         **({"scorer child": scorer._p.pid} if scorer is not None else {}),
         **({"X server": xvfb_pid()} if xvfb_pid() else {})}
c0 = {k: cpu_s(p) for k, p in procs.items()}
t0 = time.perf_counter()
mem = []
series = []                 # every `--every` s: t, RSS MB, shown / arrived in the window, VTK actors in the 3D pane
_last = {"shown": w.live.shown, "arrived": dive.recorder.pings}


def actors() -> int | None:
    return len(w.scene3d.plotter.renderer.actors) if w.scene3d is not None else None


def sample():
    t = round(time.perf_counter() - t0, 1)
    mem.append((t, round(rss_mb(), 1)))
    shown, arrived = w.live.shown - _last["shown"], dive.recorder.pings - _last["arrived"]
    _last.update(shown=w.live.shown, arrived=dive.recorder.pings)
    wal = dive.session.path.with_name(dive.session.path.name + "-wal")
    series.append({"t": t, "rss_mb": mem[-1][1], "shown": shown, "arrived": arrived, "vtk_actors": actors(),
                   "wal_mb": round(wal.stat().st_size / 2**20, 1) if wal.exists() else 0.0,
                   "py_objects": count_objects()})


_types: list = []


def count_objects() -> int | None:
    """Objects alive by type (kept at the first and the latest sample: what grows is the leak)."""
    if not args.count_objects:
        return None
    from collections import Counter
    objs = gc.get_objects()
    c = Counter(type(o).__qualname__ for o in objs)
    del objs
    _types[1:] = [c]
    if len(_types) == 1:
        _types.append(c)
    return sum(c.values())


renders = {"pane updates": 0, "render window renders": 0}
if w.scene3d is not None:
    # every render of the 3D pane's window, whoever asks for it (our update timer, Qt paint events, VTK)
    w.scene3d.plotter.ren_win.AddObserver("StartEvent", lambda *_: renders.__setitem__(
        "render window renders", renders["render window renders"] + 1))
    _upd = w.scene3d._update_timer
    _upd.timeout.connect(lambda: renders.__setitem__("pane updates", renders["pane updates"] + 1))

timer = QtCore.QTimer(interval=int(args.every * 1000), timeout=sample)
timer.start()
sample()
wait_while(lambda: True, args.seconds)
wall = time.perf_counter() - t0
sample()
cpu = {k: round((cpu_s(p) - c0[k]) / wall, 3) for k, p in procs.items()}
st = w.live.state()
errors = {k: c.consumer.errors[:3] for k, c in dive.pipeline.consumers.items() if hasattr(c, "consumer")}
lat = np.array(w.live.display_latency_ms)
print("following", w.live.following, "shown", w.live.shown, "len", len(w.session), "cur", w.session.current_index,
      file=sys.stderr)
if not lat.size:
    lat = np.array([np.nan])
arrived = dive.recorder.pings - n0
shown = w.live.shown - shown0
rate = next((t["rate_hz"] for t in st["topics"] if t["topic"] == st["sonar_topic"]), None)
w.live.stop()
veh.terminate()
veh.wait(10)
late5 = [m for t, m in mem if t >= min(300, wall / 2)]
emit("live_dive", {
    "frames": f"{args.beams} beams x {args.bins} bins uint16 at {args.rate:g} Hz (Gemini-size), Zenoh on loopback",
    "seconds": round(wall, 1), "arrived": arrived, "shown": shown, "shown_fraction": round(shown / max(arrived, 1), 4),
    "arrival_rate_hz": rate,
    "arrival_to_display_ms": {"p50": round(float(np.percentile(lat, 50)), 1), "p99": round(float(np.percentile(lat, 99)), 1),
                              "max": round(float(lat.max()), 1), "n": int(lat.size)},
    "arrival_to_committed_ms": {"p50": round(st["commit_ms_p50"], 1), "p99": round(st["commit_ms_p99"], 1)},
    "consumers": st["consumers"], "recorder": {k: st["recording"][k] for k in ("recorded", "dropped", "size_bytes")},
    "link": {"gaps": sum(t["gaps"] for t in st["topics"]), "skipped": st["skipped"]},
    "cpu_cores": cpu, "errors": errors,
    **({"3d_pane_per_s": {k: round(v / wall, 2) for k, v in renders.items()}} if w.scene3d is not None else {}),
    "rss_growth_after_first_half_or_5min_pct": round(100 * (late5[-1] - late5[0]) / late5[0], 2) if len(late5) > 1 else None,
    **({"objects_grown": dict((_types[-1] - _types[0]).most_common(15))} if len(_types) > 1 else {}),
    "series": series if len(series) <= 40 else series[:: max(1, len(series) // 40)] + series[-1:],
})
w.close()
shutil.rmtree(tmp, ignore_errors=True)      # the dive file: 1 GB a 4-minute run, 15 GB an hour
