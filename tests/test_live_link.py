"""A live dive against a real Zenoh peer on 127.0.0.1: the simulated vehicle publishes, the laptop records."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from sonardesk.core.io.ros_types import PSI, typestore
from sonardesk.core.live.dive import LiveDive, new_live_session, record
from sonardesk.core.live.rmw_zenoh import decode_attachment, encode_attachment, parse_topic_key, topic_key
from sonardesk.core.live.vehicle import SONAR_TOPIC, Vehicle
from sonardesk.core.session import Session


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(cond, timeout=10.0, step=0.02) -> bool:
    deadline = time.time() + timeout
    while time.time() < deadline:
        if cond():
            return True
        time.sleep(step)
    return cond()


class RunningVehicle:
    def __init__(self, path, endpoint, rate=20.0):
        self.v = Vehicle(path, endpoint, rate)
        self.t = threading.Thread(target=self.v.run, kwargs={"seconds": 30}, daemon=True)
        self.t.start()

    def close(self):
        self.v.stop()
        self.t.join(timeout=3)
        self.v.close()


def test_rmw_zenoh_keys_and_attachments_round_trip():
    h = typestore(True).hash_rihs01(PSI)
    k = parse_topic_key(topic_key("/sonar/image", PSI, h))
    assert (k.topic, k.msgtype, k.type_hash) == ("/sonar/image", PSI, h)
    assert k.type_hash.startswith("RIHS01_") and len(k.type_hash) == 7 + 64
    assert decode_attachment(encode_attachment(41, 123, bytes(range(16)))) == (41, 123, bytes(range(16)))
    assert decode_attachment(b"\x03abc") is None and decode_attachment(None) is None
    with pytest.raises(ValueError):
        parse_topic_key("sonar/image")


def test_pings_arrive_in_order_are_recorded_and_match_what_was_sent(sim_pool_x, tmp_path):
    ep = f"tcp/127.0.0.1:{free_port()}"
    veh = RunningVehicle(sim_pool_x, ep)
    s = new_live_session(tmp_path / "live.sonardesk")
    dive = LiveDive(s, ep)
    try:
        assert wait_for(lambda: len(s) >= 30, 15), dive.state()
    finally:
        veh.close()
        rec = dive.close()
    st = dive.link.state()
    assert rec["dropped"] == 0 and rec["stopped"] is None and st["skipped"] == 0
    assert st["sonar_topic"] == "/sonar/image" and st["nav_topic"] == "/nav/odom"
    assert {t["topic"]: t["gaps"] for t in st["topics"]} == {"/sonar/image": 0, "/nav/odom": 0}
    t = s.frames.timestamps
    assert np.all(np.diff(t) > 0)                                     # in order
    src = Session.open(sim_pool_x)
    # the recording starts wherever the looping vehicle was: find the offset, then every ping matches
    first = s.frames[0].intensity
    off = next(i for i in range(len(src)) if np.array_equal(src.frames[i].intensity, first))
    for k in range(len(s)):
        a, b = s.frames[k], src.frames[(off + k) % len(src)]
        assert np.array_equal(a.intensity, b.intensity) and np.allclose(a.bearings, b.bearings)
        if t[k] not in set(s.nav.t_ns):
            continue            # joined between a ping's navigation and the ping: its pose is the next one's
        pa, pb = s.pose_of_frame(k), src.pose_of_frame((off + k) % len(src))
        assert np.allclose(pa.xyz, pb.xyz, atol=1e-6) and np.allclose(pa.rpy, pb.rpy, atol=1e-6)
    assert len(s.nav) >= len(s) - 1
    assert s.spec.n_beams == src.spec.n_beams and abs(s.spec.aperture_v - src.spec.aperture_v) < 1e-6
    src.close()
    s.close()


def test_reconnects_after_the_publisher_restarts_and_topics_are_discovered(sim_pool_x, tmp_path):
    ep = f"tcp/127.0.0.1:{free_port()}"
    s = new_live_session(tmp_path / "live.sonardesk")
    dive = LiveDive(s, ep)                                    # the laptop first: nobody there yet
    try:
        assert wait_for(lambda: "link" in dive.link.problems, 3)
        assert "no vehicle at" in dive.link.problems["link"]
        veh = RunningVehicle(sim_pool_x, ep)
        assert wait_for(lambda: len(s) >= 5, 10), dive.state()
        found = {t["topic"]: t["type"] for t in dive.link.discover()}
        assert found["/sonar/image"] == PSI and found["/nav/odom"] == "nav_msgs/msg/Odometry"
        veh.close()
        assert wait_for(lambda: not dive.link.connected, 10)
        assert "lost" in dive.link.problems.get("link", "")
        n_before = len(s)
        veh = RunningVehicle(sim_pool_x, ep)                  # the vehicle comes back on the same address
        assert wait_for(lambda: len(s) >= n_before + 5, 15), dive.state()
        assert dive.link.reconnects >= 1 and "link" not in dive.link.problems
        assert any("reconnected" in e for e in dive.state()["events"])
        veh.close()
    finally:
        dive.close()
        s.close()


def test_malformed_and_wrong_type_messages_are_counted_and_skipped(sim_pool_x, tmp_path):
    ep = f"tcp/127.0.0.1:{free_port()}"
    veh = RunningVehicle(sim_pool_x, ep)
    s = new_live_session(tmp_path / "live.sonardesk")
    dive = LiveDive(s, ep, sonar_topic="/sonar/image", nav_topic="/nav/odom")
    try:
        assert wait_for(lambda: len(s) >= 3, 10)
        good = _one_ping(sim_pool_x)
        veh.v.put(SONAR_TOPIC, good[: len(good) // 3], time.time_ns())      # truncated on the wire
        veh.v.put(SONAR_TOPIC, b"\x00\x01\x00\x00garbage", time.time_ns())  # not a ping at all
        assert wait_for(lambda: dive.link.decoder.report.total >= 2, 5), dive.state()
        n = len(s)
        assert wait_for(lambda: len(s) >= n + 5, 5)             # the link lived on
        st = dive.state()
        assert all("cannot decode as ProjectedSonarImage" in r for r in st["skip_reasons"]), st["skip_reasons"]
        assert any("/sonar/image message" in r for r in st["recent_skips"])
        # a topic of the wrong type where the sonar was asked for: the link panel says so
        wrong = veh.v.z.declare_publisher(topic_key("/nav/odom_typo", "std_msgs/msg/String", "RIHS01_" + "0" * 64))
        dive.link.nav_topic = "/nav/odom_typo"
        wrong.put(b"\x00\x01\x00\x00\x01\x00\x00\x00\x00")
        assert wait_for(lambda: "nav" in dive.link.problems, 5)
        assert dive.link.problems["nav"] == "topic /nav/odom_typo has type std_msgs/msg/String, not navigation"
        wrong.undeclare()
    finally:
        veh.close()
        dive.close()
        s.close()


def _one_ping(path) -> bytes:
    from sonardesk.core.io.ros_encode import cdr, projected_sonar_image
    with Session.open(path) as s:
        return cdr(projected_sonar_image(s.frames[0], s.spec), PSI)


def test_a_foxglove_subscription_the_server_refuses_is_made_again(sim_pool_x):
    """A foxglove-sdk server just restarted can refuse a subscription to a channel it has only just
    advertised ("attempted to subscribe to unknown channel", seen once in CI): the link subscribes
    again and the pings come. A websockets server on 127.0.0.1 plays the server: it refuses the first
    subscription with an error status and serves the second."""
    import json as _json
    import struct
    from websockets.sync.server import serve
    from sonardesk.core.live.foxglove_link import FoxgloveLink
    ping = _one_ping(sim_pool_x)
    subs, got = [], []

    def handler(ws):
        ws.send(_json.dumps({"op": "advertise", "channels": [
            {"id": 3, "topic": "/sonar/image", "encoding": "cdr", "schemaName": PSI, "schema": ""}]}))
        t0 = time.time()
        while time.time() - t0 < 10:
            try:
                m = _json.loads(ws.recv(timeout=0.2))
            except TimeoutError:
                continue
            except Exception:
                return
            if m.get("op") != "subscribe":
                continue
            subs.append(m["subscriptions"])
            if len(subs) == 1:
                ws.send(_json.dumps({"op": "status", "level": 2, "message": "Client attempted to subscribe to unknown channel: 3"}))
                continue
            sid = m["subscriptions"][0]["id"]
            for k in range(3):
                ws.send(bytes([1]) + struct.pack("<IQ", sid, k) + ping)

    port = free_port()
    with serve(handler, "127.0.0.1", port, subprotocols=["foxglove.websocket.v1"]) as server:
        threading.Thread(target=server.serve_forever, daemon=True).start()
        link = FoxgloveLink(f"ws://127.0.0.1:{port}", on_ping=lambda f, t: got.append(f))
        try:
            assert wait_for(lambda: len(got) >= 3, 10), (subs, link.problems)
        finally:
            link.close()
            server.shutdown()
    assert len(subs) == 2 and link.resubscribes == 1
    assert subs[1][0]["id"] != subs[0][0]["id"] and subs[1][0]["channelId"] == 3


def test_record_reports_an_unreachable_address_in_one_line(tmp_path):
    rep = record(tmp_path / "x.sonardesk", f"tcp/127.0.0.1:{free_port()}", seconds=1.0)
    assert rep["frames"] == 0 and "no vehicle at" in rep["problem"]
    r = subprocess.run([sys.executable, "-m", "sonardesk.app", "record", "nowhere", "--out", str(tmp_path / "y.sonardesk")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "not a Zenoh endpoint" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def _kill_9_while_recording(cmd: list[str], vehicle_path, ep: str, out, env=None, connect_s: float = 25.0) -> None:
    """Start a recorder process, publish pings until it has recorded some, 2 s more, kill -9 right after a
    ping; the session must reopen (the WAL replayed) with at most the ping in flight lost."""
    rec = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    try:
        v = Vehicle(vehicle_path, ep, rate=20.0, loop=True)
        try:
            assert wait_for(lambda: out.exists(), connect_s), "the recorder never created its session"
            seen = []
            t0 = time.time()
            while time.time() - t0 < connect_s and not seen:
                v.publish_ping(0, time.time_ns())
                time.sleep(0.05)
                with Session.open(out, check=False) as s:
                    if len(s):
                        seen.append(len(s))
            assert seen, "the recorder never got a ping"
            sent_before = v.stats.pings
            for k in range(40):
                v.publish_ping(k % 40, time.time_ns())
                time.sleep(0.05)
            sent = v.stats.pings
            assert rec.poll() is None, "the recorder exited before it was killed"
            os.kill(rec.pid, signal.SIGKILL)
            rec.wait(timeout=10)
        finally:
            v.close()
    finally:
        if rec.poll() is None:
            rec.kill()
    with Session.open(out) as s:                               # reopens; the WAL is replayed
        n = len(s)
        assert n >= seen[0] + (sent - sent_before) - 1, (n, seen, sent, sent_before)
        assert s.frames[n - 1].intensity.size > 0 and len(s.nav) >= n - 1


def test_kill_9_during_a_live_recording_loses_at_most_the_ping_in_flight(sim_pool_x, tmp_path):
    ep = f"tcp/127.0.0.1:{free_port()}"
    out = tmp_path / "killed.sonardesk"
    _kill_9_while_recording([sys.executable, "-m", "sonardesk.app", "record", ep, "--out", str(out), "--seconds", "60"],
                            sim_pool_x, ep, out)


def test_kill_9_of_the_window_during_a_dive_loses_at_most_the_ping_in_flight(sim_pool_x, tmp_path):
    """The pilot's window itself, recording a dive with its panels and consumers running, killed -9."""
    if not os.environ.get("DISPLAY"):
        pytest.skip("needs an X display (the test command runs under Xvfb)")
    ep = f"tcp/127.0.0.1:{free_port()}"
    out = tmp_path / "window-killed.sonardesk"
    env = dict(os.environ, QT_QPA_PLATFORM="xcb", XDG_CONFIG_HOME=str(tmp_path / "config"), HOME=str(tmp_path))
    _kill_9_while_recording([sys.executable, "-m", "sonardesk.app", "--connect", ep, "--record", str(out)],
                            sim_pool_x, ep, out, env=env, connect_s=60.0)


def test_a_bag_still_being_recorded_is_followed_within_a_ping(sim_pool_x, tmp_path):
    """rosbag2's sqlite3 storage commits as it records; rosbags' writer commits at close, so the writer's
    connection is committed after each message here, as rosbag2 does."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from sonardesk.core.io.ros_encode import ODOMETRY, cdr, odometry, projected_sonar_image
    from sonardesk.core.sonar.nav import Pose
    bag = tmp_path / "growing"
    ts = typestore(True)
    src = Session.open(sim_pool_x)
    s = new_live_session(tmp_path / "followed.sonardesk")
    with Writer(bag, version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        ci = w.add_connection("/sonar/image", PSI, typestore=ts)
        cn = w.add_connection("/nav/odom", ODOMETRY, typestore=ts)
        w.storage.conn.commit()
        dive = LiveDive(s, str(bag))
        try:
            delays = []
            for i in range(12):
                t = time.time_ns()
                p = src.pose_of_frame(i)
                w.write(cn, t, cdr(odometry(Pose(t, p.xyz, p.rpy)), ODOMETRY))
                w.write(ci, t, cdr(projected_sonar_image(src.frames[i], src.spec, t_ns=t), PSI))
                w.storage.conn.commit()
                t0 = time.perf_counter()
                assert wait_for(lambda: len(s) == i + 1, 5), dive.state()
                delays.append(time.perf_counter() - t0)
            assert np.median(delays) < 1.0     # as it is written, not at close (the ping-period figure: bench_live)
            for i in range(12):
                assert np.array_equal(s.frames[i].intensity, src.frames[i].intensity)
            assert np.allclose(s.pose_of_frame(5).xyz, src.pose_of_frame(5).xyz, atol=1e-6)
            assert dive.state()["transport"] == "bag" and dive.state()["skipped"] == 0
        finally:
            dive.close()
    src.close()
    s.close()


def test_bad_input_mid_dive_is_reported_and_the_recording_keeps_what_is_valid(sim_pool_x, tmp_path):
    """A ping whose beam count changes (stored with its own geometry), a navigation stream that stops (said),
    and a disk that fills up (recording stops with a message, nothing before it lost)."""
    from sonardesk.core.io.ros_encode import cdr, projected_sonar_image
    from sonardesk.core.sim import simulate
    wide = tmp_path / "wide.sonardesk"
    simulate("pool-x", wide, seed=4, frames=3, beams=96, bins=128).close()
    ep = f"tcp/127.0.0.1:{free_port()}"
    v = Vehicle(sim_pool_x, ep, rate=20.0)
    s = new_live_session(tmp_path / "live.sonardesk")
    dive = LiveDive(s, ep)
    dive.link.silent_s = 0.5
    try:
        assert wait_for(lambda: dive.link.connected, 10)
        for k in range(5):
            v.publish_ping(k, time.time_ns())
            time.sleep(0.05)
        assert wait_for(lambda: len(s) == 5, 5)
        with Session.open(wide) as w:                         # the sonar switches to 96 beams
            v.put(SONAR_TOPIC, cdr(projected_sonar_image(w.frames[0], w.spec, t_ns=time.time_ns()), PSI), time.time_ns())
        assert wait_for(lambda: len(s) == 6, 5)
        assert s.frames[5].n_beams == 96 and s.frames[4].n_beams == 64
        assert any("beam count changed from 64 to 96" in x for x in dive.state()["warnings"])
        # navigation stops while pings go on: the link panel says so
        for k in range(12):
            v.put(SONAR_TOPIC, _one_ping(sim_pool_x), time.time_ns())
            time.sleep(0.08)
        assert wait_for(lambda: "nav silent" in dive.link.problems, 3), dive.link.problems
        assert "/nav/odom: nothing for" in dive.link.problems["nav silent"]
        # the disk fills up: recording stops with a clear message; the pings before stay
        n = len(s)
        dive.recorder.min_free = 10**18
        dive.recorder._last_disk_check = 0.0
        v.publish_ping(0, time.time_ns())
        assert wait_for(lambda: dive.recorder.stopped is not None, 5)
        assert dive.recorder.stopped.startswith(f"disk full: recording stopped at ping {n}")
        v.publish_ping(1, time.time_ns())
        time.sleep(0.3)
        assert len(s) == n
    finally:
        dive.close()
        v.close()
    with Session.open(tmp_path / "live.sonardesk") as again:
        assert len(again) == n and again.frames[n - 1].intensity.size


def test_an_mcap_bag_being_written_is_followed_chunk_by_chunk(tmp_path):
    """rosbags' MCAP writer closes a chunk past 1 MiB: a Gemini-size ping (1.2 MB) is one chunk, so each ping
    is followed as it is written; the footer, written at close, ends nothing that was already read."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from sonardesk.core.io.ros_encode import cdr, projected_sonar_image
    from sonardesk.core.sonar.frame import PolarFrame, SonarSpec
    rng = np.random.default_rng(0)
    spec = SonarSpec(n_beams=500, n_bins=1200)
    bearings, ranges = np.linspace(-1, 1, 500), np.linspace(0.5, 30, 1200)
    pings = [PolarFrame(rng.integers(0, 4000, (1200, 500), dtype=np.uint16), bearings, ranges, 0, spec) for _ in range(6)]
    bag = tmp_path / "growing_mcap"
    s = new_live_session(tmp_path / "followed.sonardesk")
    ts = typestore(True)
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        ci = w.add_connection("/sonar/image", PSI, typestore=ts)
        dive = LiveDive(s, str(bag))
        delays = []
        for i, f in enumerate(pings):
            t = time.time_ns()
            w.write(ci, t, cdr(projected_sonar_image(f, spec, t_ns=t), PSI))
            t0 = time.perf_counter()
            assert wait_for(lambda: len(s) == i + 1, 5), dive.state()
            delays.append(time.perf_counter() - t0)
        assert np.median(delays) < 1.0, delays   # as it is written, not at close (the ping-period figure: bench_live)
    time.sleep(0.2)                                                   # the footer and summary, written at close
    st = dive.state()
    dive.close()
    assert len(s) == 6 and st["skipped"] == 0 and "link" not in st["problems"], st
    assert all(np.array_equal(s.frames[i].intensity, pings[i].intensity) for i in range(6))
    s.close()


def test_a_vehicle_served_as_foxglove_bridge_serves_one_is_recorded_and_reconnects(sim_pool_x, tmp_path):
    """The Foxglove WebSocket protocol (foxglove-sdk's server, as foxglove_bridge serves a ROS 2 vehicle)."""
    ep = f"ws://127.0.0.1:{free_port()}"
    veh = RunningVehicle(sim_pool_x, ep)
    s = new_live_session(tmp_path / "live.sonardesk")
    dive = LiveDive(s, ep)
    try:
        assert wait_for(lambda: len(s) >= 20, 15), dive.state()
        st = dive.state()
        assert st["transport"] == "foxglove" and st["sonar_topic"] == "/sonar/image" and st["nav_topic"] == "/nav/odom"
        found = {t["topic"]: t["type"] for t in dive.link.discover()}
        assert found == {"/sonar/image": PSI, "/nav/odom": "nav_msgs/msg/Odometry"}
        src = Session.open(sim_pool_x)
        first = s.frames[0].intensity
        off = next(i for i in range(len(src)) if np.array_equal(src.frames[i].intensity, first))
        assert all(np.array_equal(s.frames[k].intensity, src.frames[(off + k) % len(src)].intensity) for k in range(20))
        assert np.allclose(s.pose_of_frame(5).xyz, src.pose_of_frame((off + 5) % len(src)).xyz, atol=1e-6)
        src.close()
        veh.close()
        assert wait_for(lambda: not dive.link.connected, 10)
        n = len(s)
        veh = RunningVehicle(sim_pool_x, ep)
        assert wait_for(lambda: len(s) >= n + 5, 15), dive.state()
        assert dive.link.reconnects >= 1 and st["skipped"] == 0
    finally:
        veh.close()
        dive.close()
        s.close()
    bad = subprocess.run([sys.executable, "-m", "sonardesk.app", "record", "ws://nowhere", "--out", str(tmp_path / "z")],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "not a Foxglove WebSocket address" in bad.stderr
