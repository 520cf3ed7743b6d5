"""ROS 1 / ROS 2 import (ProjectedSonarImage, images, navigation), export round trips, bad input, fuzzing."""

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rosbag_helpers import T0, BagWriter, header, psi_msg, sonar_frames, write_psi_bag
from sonardesk.core.io import ImportProblem, export_bag, import_bag, list_topics
from sonardesk.core.io.errors import FrameSkip
from sonardesk.core.io.ros_types import PSI, typestore
from sonardesk.core.io.rosbag import projected_to_frame
from sonardesk.core.session import Session
from sonardesk.core.sonar import FanGeometry, SonarSpec


@pytest.mark.parametrize("ros2,storage", [(True, "sqlite3"), (True, "mcap"), (False, None)])
def test_projected_sonar_image_import(tmp_path, ros2, storage):
    bag = tmp_path / ("bag2" if ros2 else "log.bag")
    frames, bearings, ranges = write_psi_bag(bag, 5, ros2, storage or "sqlite3")
    topics = {t["topic"]: t for t in list_topics(bag)}
    assert topics["/sonar/image"]["type"] == PSI and topics["/sonar/image"]["count"] == 5
    assert topics["/nav/odom"]["role"] == "navigation"
    out = tmp_path / "s.sonardesk"
    rep = import_bag(bag, out)
    assert rep["frames"] == 5 and rep["skipped"] == 0 and rep["nav_samples"] == 12
    with Session.open(out) as s:
        assert len(s) == 5
        for i in range(5):
            f = s.frames[i]
            assert f.t_ns == T0 + i * 100_000_000                       # header stamp, exactly
            assert np.array_equal(f.intensity, frames[i]) and f.intensity.dtype == np.uint16
            assert np.allclose(f.bearings, bearings, atol=1e-12)        # sorted starboard-positive, non-uniform
            assert np.array_equal(f.ranges, ranges.astype(np.float64))
        assert s.spec.aperture_v == pytest.approx(0.35, abs=1e-6) and s.spec.sound_speed == pytest.approx(1490)
        # navigation: ENU (x east 1.0+0.1k, y north 2, z up -3) -> NED, matched to the frame's time
        p = s.pose_of_frame(2)
        k = (2 * 100_000_000 + 50_000_000) / 50_000_000
        assert np.allclose(p.xyz, (2.0, 1.0 + 0.1 * k, 3.0), atol=1e-9)
        assert p.rpy[2] == pytest.approx(np.pi / 2)  # ENU yaw 0 (facing east) = NED heading 90 deg
        assert p.cov is not None and p.cov[0, 0] == pytest.approx(0.01)


def test_export_import_round_trip_is_bit_exact(tmp_path, sim_pool_x):
    bag = tmp_path / "exported"
    with Session.open(sim_pool_x) as s:
        r = export_bag(s, bag, frames="5:25")
        assert r["frames"] == 20 and r["poses"] == 20
        out = tmp_path / "back.sonardesk"
        rep = import_bag(bag, out)
        assert rep["frames"] == 20
        with Session.open(out) as b:
            for i in range(20):
                fa, fb = s.frames[5 + i], b.frames[i]
                assert fa.intensity.tobytes() == fb.intensity.tobytes()
                assert fa.t_ns == fb.t_ns
                assert np.allclose(fa.bearings, fb.bearings, atol=1e-12)
                assert np.allclose(fa.ranges, fb.ranges, atol=1e-5)        # ranges travel as float32
                pa, pb = s.pose_of_frame(5 + i), b.pose_of_frame(i)
                assert np.allclose(pa.xyz, pb.xyz, atol=1e-9) and np.allclose(pa.rpy, pb.rpy, atol=1e-9)


def test_mcap_export_is_readable(tmp_path, sim_pool_x):
    with Session.open(sim_pool_x) as s:
        export_bag(s, tmp_path / "m", storage="mcap", frames=":3")
    assert {t["topic"] for t in list_topics(tmp_path / "m")} == {"/sonar/image", "/nav/pose"}


def _fan_image(polar: np.ndarray, bearings, ranges) -> np.ndarray:
    g = FanGeometry.fit(bearings, ranges, width=400, height=300)
    return g.remap(polar)


@pytest.mark.parametrize("compressed", [False, True])
def test_fan_image_topics(tmp_path, compressed):
    bag = tmp_path / "img"
    fov = np.radians(90)
    bearings = np.linspace(-fov / 2, fov / 2, 64)
    ranges = np.linspace(1.0, 10.0, 200)
    # smooth returns (features a few beams wide), bright enough that the wedge is non-zero everywhere
    polars = [np.clip(40 + 60 * cv2.GaussianBlur(np.random.default_rng(i).standard_normal((200, 64)), (0, 0), 3) * 3, 5, 255)
              .astype(np.uint8) for i in range(4)]
    with BagWriter(bag) as bw:
        T = bw.ts.types
        for i, p in enumerate(polars):
            fan = _fan_image(p, bearings, ranges)
            t = T0 + i * 50_000_000
            if compressed:
                ok, enc = cv2.imencode(".png", fan)
                msg = T["sensor_msgs/msg/CompressedImage"](header=header(bw.ts, t), format="png", data=enc.ravel())
                bw.write("/fls/compressed", "sensor_msgs/msg/CompressedImage", t, msg)
            else:
                msg = T["sensor_msgs/msg/Image"](header=header(bw.ts, t), height=fan.shape[0], width=fan.shape[1],
                                                 encoding="mono8", is_bigendian=0, step=fan.shape[1], data=fan.ravel())
                bw.write("/fls/image", "sensor_msgs/msg/Image", t, msg)
    out = tmp_path / "s.sonardesk"
    dr = ranges[1] - ranges[0]
    rep = import_bag(bag, out, n_beams=64, fan_range_m=ranges[-1] + dr / 2)
    assert rep["frames"] == 4
    with Session.open(out) as s:
        assert np.degrees(s.spec.fov_h) == pytest.approx(90 * 64 / 63, abs=1.0)   # the wedge includes half a beam each side
        f = s.frames[1]
        assert f.n_beams == 64 and f.t_ns == T0 + 50_000_000
        assert f.ranges[-1] == pytest.approx(ranges[-1], abs=3 * dr) and f.ranges[0] == pytest.approx(ranges[0], abs=3 * dr)
        rows = np.clip(np.searchsorted(f.ranges, ranges), 0, f.n_bins - 1)
        back = f.intensity[rows].astype(float)       # the imported frame sampled at the original bins
        assert np.corrcoef(back[20:-20, 5:-5].ravel(), polars[1][20:-20, 5:-5].ravel())[0, 1] > 0.9


def test_wrong_topic_type_and_missing_topic(tmp_path):
    bag = tmp_path / "b"
    write_psi_bag(bag, 2)
    with pytest.raises(ImportProblem, match="not a sonar message"):
        import_bag(bag, tmp_path / "x.sonardesk", topic="/nav/odom")
    with pytest.raises(ImportProblem, match="no topic '/nope'"):
        import_bag(bag, tmp_path / "x.sonardesk", topic="/nope")
    assert not (tmp_path / "x.sonardesk").exists()


def test_truncated_and_garbage_bags(tmp_path):
    bag = tmp_path / "log.bag"
    write_psi_bag(bag, 6, ros2=False)
    data = bag.read_bytes()
    cut = tmp_path / "cut.bag"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(ImportProblem) as e:
        import_bag(cut, tmp_path / "c.sonardesk")
    assert "cut.bag" in str(e.value) and "\n" not in str(e.value)
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"#ROSBAG V2.0\n" + b"\x00" * 50)
    with pytest.raises(ImportProblem, match="cannot read"):
        list_topics(junk)
    assert not any(p.name.startswith("c.sonardesk") for p in tmp_path.iterdir())


def test_partly_damaged_log_keeps_valid_frames(tmp_path):
    bag = tmp_path / "dmg"
    good = sonar_frames(4, 30, 16)
    b = np.linspace(-1, 1, 16)
    r = 1 + 0.1 * np.arange(30)
    with BagWriter(bag) as bw:
        ts = bw.ts
        for i, a in enumerate(good):
            bw.write("/s", PSI, T0 + i, psi_msg(ts, T0 + i, a, b, r))
        bw.write("/s", PSI, T0 + 10, psi_msg(ts, T0 + 10, good[0][:, :15], b, r))          # size != beam_count
        bw.write("/s", PSI, T0 + 11, psi_msg(ts, T0 + 11, good[0], b, r[::-1]))             # ranges not monotonic
        rn = r.copy()
        rn[3] = np.nan
        bw.write("/s", PSI, T0 + 12, psi_msg(ts, T0 + 12, good[0], b, rn))                  # NaN range
        bw.write("/s", PSI, T0 + 13, psi_msg(ts, T0 + 13, good[0], b, r, beam_count=17))   # beam_count lies
    rep = import_bag(bag, tmp_path / "s.sonardesk")
    assert rep["frames"] == 4 and rep["skipped"] == 4
    reasons = " ".join(rep["reasons"])
    assert "expected 30 ranges x 16 beams" in reasons and "not monotonic" in reasons and "NaN" in reasons
    assert "beam_directions" in reasons
    assert all("message" in e for e in rep["examples"])
    with Session.open(tmp_path / "s.sonardesk") as s:
        assert len(s) == 4 and json.loads(s.store.get_meta("import"))["skipped"]["skipped"] == 4


def test_no_valid_frame_leaves_nothing(tmp_path):
    bag = tmp_path / "bad"
    with BagWriter(bag) as bw:
        a = sonar_frames(1, 10, 8)[0]
        bw.write("/s", PSI, T0, psi_msg(bw.ts, T0, a, np.linspace(-1, 1, 8), np.arange(10.0)[::-1]))
    with pytest.raises(ImportProblem, match="no valid frames"):
        import_bag(bag, tmp_path / "s.sonardesk")
    assert list(tmp_path.iterdir()) == [bag]


def test_reference_in_place(tmp_path):
    bag = tmp_path / "ref"
    frames, _, _ = write_psi_bag(bag, 4)
    out = tmp_path / "r.sonardesk"
    rep = import_bag(bag, out, reference=True)
    assert rep["reference_in_place"]
    with Session.open(out) as s:
        assert s.store.count("frames", "WHERE data IS NULL") == 4
        assert np.array_equal(s.frames[2].intensity, frames[2])


def test_cli_import_list_and_export(tmp_path):
    bag = tmp_path / "b"
    write_psi_bag(bag, 3)
    run = lambda *a: subprocess.run([sys.executable, "-m", "sonardesk.app", *a], capture_output=True, text=True)
    r = run("import", "--list", str(bag))
    assert r.returncode == 0 and {"/sonar/image", "/nav/odom"} <= {t["topic"] for t in json.loads(r.stdout)}
    r = run("import", str(bag), "--out", str(tmp_path / "s.sonardesk"), "--nav-topic", "/nav/odom")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["frames"] == 3
    r = run("export", str(tmp_path / "s.sonardesk"), "--out", str(tmp_path / "e"), "--storage", "mcap")
    assert r.returncode == 0, r.stderr
    r = run("import", str(tmp_path / "missing.bag"), "--out", str(tmp_path / "z.sonardesk"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "missing.bag" in r.stderr


SPEC = SonarSpec()


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n_bins=st.integers(0, 6), n_beams=st.integers(0, 5), code=st.integers(0, 11), extra=st.integers(-3, 3),
       big=st.booleans(), beam_count=st.integers(-1, 6),
       ranges=st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), max_size=6))
def test_fuzz_projected_sonar_image(n_bins, n_beams, code, extra, big, beam_count, ranges):
    """Any message either becomes a valid frame or is skipped with a reason: never a crash."""
    ts = typestore(True)
    T = ts.types
    size = max(n_bins * n_beams * 2 + extra, 0)
    img = T["marine_acoustic_msgs/msg/SonarImageData"](is_bigendian=big, dtype=code, beam_count=max(beam_count, 0),
                                                       data=np.arange(size, dtype=np.uint8))
    dirs = [T["geometry_msgs/msg/Vector3"](x=0.0, y=float(np.sin(b)), z=float(np.cos(b)))
            for b in np.linspace(-0.5, 0.5, n_beams)]
    ping = T["marine_acoustic_msgs/msg/PingInfo"](frequency=1.0, sound_speed=1.0, tx_beamwidths=np.zeros(0, np.float32),
                                                  rx_beamwidths=np.zeros(0, np.float32))
    msg = T[PSI](header=header(ts, 5), ping_info=ping, beam_directions=dirs, ranges=np.array(ranges, np.float32), image=img)
    raw = ts.serialize_cdr(msg, PSI)
    try:
        f = projected_to_frame(ts.deserialize_cdr(raw, PSI), "fuzz", SPEC)
    except FrameSkip as e:
        assert str(e).startswith("fuzz")
    else:
        assert f.intensity.shape == (len(ranges), n_beams)
