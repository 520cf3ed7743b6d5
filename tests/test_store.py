"""Session store: round trip, lazy frames, migrations, bad files, undoable commands, nav."""

import sqlite3

import numpy as np
import pytest

from sonardesk.core.session import LabelSegments, SCHEMA_VERSION, Session, SessionError, SessionStore, SetFrameFeatures, \
    SetFrameInformative
from sonardesk.core.session.operator_commands import AddClass, RenameClass
from sonardesk.core.sonar import Mounting, NavTrack, PolarFrame, SonarSpec


def _frames(spec, n, dtype=np.uint16, seed=0):
    rng = np.random.default_rng(seed)
    b = spec.bearings() ** 3 / spec.bearings().max() ** 2  # non-uniform
    for i in range(n):
        yield PolarFrame(rng.integers(0, 4000, (spec.n_bins, spec.n_beams)).astype(dtype), b, spec.ranges(),
                         1_000_000_000 + i * 50_000_000, spec)


def test_round_trip_frames_nav_and_meta(tmp_path):
    spec = SonarSpec("test", n_beams=32, n_bins=50, min_range=1.0)
    m = Mounting((0.5, 0, 0.1), (0, -0.35, 0))
    s = Session.create(tmp_path / "a.sonardesk", spec, m)
    frames = list(_frames(spec, 12))
    s.append_frames(frames)
    t = np.array([f.t_ns for f in frames])
    s.set_nav(NavTrack(t, np.random.rand(12, 3), np.zeros((12, 3)), np.tile(np.eye(6), (12, 1, 1))))
    s.close()
    s = Session.open(tmp_path / "a.sonardesk")
    assert len(s) == 12 and s.spec == spec and s.mounting == m
    for i in (0, 5, 11):
        f = s.frames[i]
        assert f.intensity.dtype == np.uint16
        assert np.array_equal(f.intensity, frames[i].intensity)
        assert np.array_equal(f.bearings, frames[i].bearings) and f.t_ns == frames[i].t_ns
    assert len(s.nav) == 12 and s.nav.cov.shape == (12, 6, 6)
    assert s.frames.index_at(t[4] + 10) == 4
    s.close()


def test_nav_interpolation_between_samples():
    tr = NavTrack(np.array([0, 1_000_000_000]), np.array([[0, 0, 0], [2, 4, 6.0]]),
                  np.array([[0, 0, 0], [0, 0, np.pi / 2]]))
    p = tr.pose_at(500_000_000)
    assert np.allclose(p.xyz, (1, 2, 3)) and p.rpy[2] == pytest.approx(np.pi / 4)


def test_operator_edits_are_undoable_and_on_disk(tmp_path):
    path = tmp_path / "b.sonardesk"
    s = Session.create(path)
    s.append_frames(_frames(SonarSpec(n_beams=8, n_bins=10), 3))
    with s.store.transaction() as c:
        sid = c.execute("INSERT INTO segments(frame_idx, run_id, bbox, n_px, mask, features) VALUES (1,1,'[]',4,x'00','{}')").lastrowid
    seen = []
    s.events.segment_labels_changed.connect(seen.append)
    pole = s.class_by_name("pole").id
    s.commands.push(LabelSegments([sid], pole))
    assert seen == [1] and s.segment_labels(1)[sid][0] == pole
    # a second process sees it at once (committed, not buffered)
    other = sqlite3.connect(path)
    assert other.execute("SELECT class_id FROM segment_labels").fetchone()[0] == pole
    s.commands.undo()
    assert s.segment_labels(1) == {}
    assert other.execute("SELECT COUNT(*) FROM segment_labels").fetchone()[0] == 0
    s.commands.redo()
    assert s.segment_labels(1)[sid][0] == pole
    s.commands.push(SetFrameInformative(2, True))
    s.commands.push(SetFrameFeatures(2, [(0, 5.0, 0.1), (1, 6.0, -0.2)], annotate_ms=2600))
    assert s.frame_labels() == {2: True} and len(s.features(2)) == 2
    s.commands.undo()
    assert s.features(2) == []
    s.commands.push(RenameClass(pole, "pile"))
    assert s.class_by_name("pile") is not None
    s.commands.undo()
    assert s.class_by_name("pole") is not None
    s.commands.push(AddClass("tyre", "#000000"))
    assert [c.name for c in s.classes()][-1] == "tyre"
    kinds = [r[0] for r in s.store.conn.execute("SELECT kind FROM events")]
    assert "label_segments" in kinds and "unlabel_segments" in kinds
    s.close()


def test_migration_from_v1(tmp_path):
    p = tmp_path / "old.sonardesk"
    st = SessionStore.create(p, version=1)
    with st.transaction() as c:
        c.execute("INSERT INTO features(frame_idx, feature_id, r, theta, t_made) VALUES (0, 1, 2.0, 0.1, 5)")
    st.close()
    s = Session.open(p)
    assert s.store.schema_version == SCHEMA_VERSION
    assert s.store.get_meta("migrated_from") == "1"
    assert s.features(0) == [(1, 2.0, 0.1)]
    s.commands.push(SetFrameFeatures(0, [(None, 3.0, 0.0)], annotate_ms=100.0))  # v2 column works
    s.close()


@pytest.mark.parametrize("content,msg", [
    (b"", "empty"),
    (b"hello, I am a text file\n" * 10, "not an SQLite database"),
    (b"SQLite format 3\x00" + b"\x10\x00" + b"\x00" * 20, "truncated"),
])
def test_bad_files_give_one_line_errors(tmp_path, content, msg):
    p = tmp_path / "bad.sonardesk"
    p.write_bytes(content)
    with pytest.raises(SessionError) as e:
        Session.open(p)
    assert str(p) in str(e.value) and msg in str(e.value) and "\n" not in str(e.value)


def test_truncated_session(tmp_path):
    p = tmp_path / "t.sonardesk"
    s = Session.create(p)
    s.append_frames(_frames(SonarSpec(n_beams=64, n_bins=200), 20))
    s.close()
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(SessionError, match="truncated|damaged"):
        Session.open(p)


def test_other_sqlite_and_newer_schema(tmp_path):
    p = tmp_path / "other.db"
    c = sqlite3.connect(p)
    c.execute("CREATE TABLE t (x)")
    c.commit()
    c.close()
    with pytest.raises(SessionError, match="not a SonarDesk session"):
        Session.open(p)
    q = tmp_path / "new.sonardesk"
    Session.create(q).close()
    c = sqlite3.connect(q)
    c.execute("UPDATE meta SET value='99' WHERE key='schema_version'")
    c.commit()
    c.close()
    with pytest.raises(SessionError, match="newer SonarDesk"):
        Session.open(q)
    with pytest.raises(SessionError, match="no such file"):
        Session.open(tmp_path / "missing.sonardesk")
    with pytest.raises(SessionError, match="folder"):
        Session.open(tmp_path)


def test_frames_by_reference(tmp_path):
    from sonardesk.core.session import register_source_kind
    arrays = {str(i): np.full((10, 8), i, np.uint8) for i in range(5)}
    register_source_kind("test-dict", lambda uri, ref, meta: arrays[ref])
    s = Session.create(tmp_path / "r.sonardesk")
    sid = s.frames.add_source("test-dict", "mem://")
    spec = SonarSpec(n_beams=8, n_bins=10)
    fr = [PolarFrame(arrays[str(i)], spec.bearings(), spec.ranges(), i) for i in range(5)]
    s.append_frames(fr, source_id=sid, refs=[str(i) for i in range(5)])
    assert s.store.conn.execute("SELECT COUNT(*) FROM frames WHERE data IS NULL").fetchone()[0] == 5
    assert s.frames[3].intensity[0, 0] == 3
    s.close()


def test_frame_validation():
    from sonardesk.core.sonar.frame import FrameError
    spec = SonarSpec(n_beams=4, n_bins=5)
    with pytest.raises(FrameError, match="not strictly increasing"):
        PolarFrame(np.zeros((5, 4), np.uint8), spec.bearings()[::-1], spec.ranges(), 0).validate()
    with pytest.raises(FrameError, match="ranges for"):
        PolarFrame(np.zeros((5, 4), np.uint8), spec.bearings(), spec.ranges()[:3], 0).validate()
    with pytest.raises(FrameError, match="NaN"):
        PolarFrame(np.full((5, 4), np.nan, np.float32), spec.bearings(), spec.ranges(), 0).validate()


def test_pings_lz4_cannot_shrink_are_stored_raw_and_lz4_is_tried_again_later(tmp_path):
    """Speckle all the way out is stored raw (lz4 cost the live recorder 2.3 ms a Gemini ping for 6 %);
    a ping with a dark water column is still compressed; after `probe_every` raw pings lz4 is tried
    again; every ping reads back exactly, in this process and after reopening."""
    spec = SonarSpec("test", n_beams=16, n_bins=40)
    rng = np.random.default_rng(5)
    speckle = [rng.integers(0, 65535, (40, 16)).astype(np.uint16) for _ in range(6)]
    dark = np.zeros((40, 16), np.uint16)
    dark[30:34] = 900
    pings = speckle[:3] + [dark] + speckle[3:] + [dark, dark]
    s = Session.create(tmp_path / "c.sonardesk", spec)
    s.frames.codec.probe_every = 3
    for k, a in enumerate(pings):          # one at a time, as the recorder appends
        s.append_frames([PolarFrame(a, spec.bearings(), spec.ranges(), 1_000 + k, spec)])
    codecs = [r[0] for r in s.store.reader().execute("SELECT codec FROM frames ORDER BY idx")]
    # 0: tried, raw; 1-3: raw untried (the dark ping 3 too); 4: tried, raw; 5-7 untried; 8: dark, tried: lz4
    assert codecs == ["raw"] * 8 + ["lz4"], codecs
    s.close()
    s = Session.open(tmp_path / "c.sonardesk")
    for k, a in enumerate(pings):
        assert s.frames[k].intensity.dtype == np.uint16 and np.array_equal(s.frames[k].intensity, a)
    s.close()


def test_the_frames_scored_at_least_a_threshold_are_those_the_full_scores_give(tmp_path):
    """The timeline's informative marks come from one query, not from every score of a long dive."""
    from sonardesk.core.session import WeightsId
    spec = SonarSpec("test", n_beams=8, n_bins=10)
    s = Session.create(tmp_path / "sc.sonardesk", spec)
    s.append_frames(list(_frames(spec, 30)))
    rng = np.random.default_rng(2)
    w = WeightsId("net", "0" * 64, "test")
    idx = rng.choice(30, 20, replace=False)
    s.set_scores(w, idx, rng.random(20))
    want = np.flatnonzero(np.nan_to_num(s.scores(w)) >= 0.5)
    assert np.array_equal(s.frames_scored_at_least(w, 0.5), want) and want.size > 0
    s.close()


def test_frame_times_extended_ping_by_ping_are_the_stored_ones_and_old_views_keep_theirs(tmp_path):
    """A live dive extends the frame times one ping at a time (a buffer grown by doubling, not a copy a
    ping): they equal what the store holds, and a view taken earlier never changes."""
    spec = SonarSpec("test", n_beams=4, n_bins=6)
    s = Session.create(tmp_path / "t.sonardesk", spec)
    frames = list(_frames(spec, 2600))
    s.append_frames(frames[:3])
    early = s.frames.timestamps.copy(), s.frames.timestamps
    for k in range(3, 2600, 7):
        s.append_frames(frames[k:k + 7])
        if k == 1004:
            mid = s.frames.timestamps
    t = s.frames.timestamps
    assert t.size == 2600 and np.array_equal(t, [f.t_ns for f in frames])
    assert np.array_equal(early[1], early[0]) and np.array_equal(mid, t[:mid.size])
    assert t.base is not None and t.base.size >= 2600             # a view of the grown buffer
    s.close()
    with Session.open(tmp_path / "t.sonardesk") as s2:
        assert np.array_equal(s2.frames.timestamps, t)


def test_the_frame_count_is_a_seek_of_the_last_index_not_a_scan(tmp_path):
    """The live children ask how many frames the file holds for every ping: the answer must not walk
    the table (a long dive's pings), and must be what COUNT(*) says, empty file included."""
    from sonardesk.core.session.frames import FRAME_COUNT_SQL
    spec = SonarSpec("test", n_beams=4, n_bins=6)
    s = Session.create(tmp_path / "n.sonardesk", spec)
    assert s.frames._stored_count() == 0 == len(s)
    s.append_frames(list(_frames(spec, 37)))
    plan = " ".join(str(r[-1]) for r in s.store.conn.execute("EXPLAIN QUERY PLAN " + FRAME_COUNT_SQL))
    assert "SCAN" not in plan.upper() and "SEARCH" in plan.upper(), plan
    other = Session.open(tmp_path / "n.sonardesk")          # another process's view of the same file
    s.append_frames(list(_frames(spec, 5, seed=1)))
    assert other.frames.sync() == 42 == s.store.count("frames") and len(other) == 42
    other.close()
    s.close()


def test_salvage_keeps_the_operator_s_choices_and_mends_one_whose_model_was_lost(tmp_path):
    """The segmenter, the informative weights and the live link chosen in a session come through a
    salvage; a chosen learned segmenter whose model row was lost goes back to the peak rule, and the
    report says so (before, every such choice was dropped and the session forgot them)."""
    import json
    import sqlite3
    import numpy as np
    from sonardesk.core.session import Session
    from sonardesk.core.session.salvage import salvage
    from sonardesk.core.sonar import PolarFrame, SonarSpec
    src = tmp_path / "a.sonardesk"
    s = Session.create(src)
    spec = SonarSpec(n_beams=8, n_bins=10)
    s.append_frames(PolarFrame(np.zeros((10, 8), np.uint8), spec.bearings(), spec.ranges(), k) for k in range(3))
    mid = s.add_model("learned-segmenter", "seg", {}, b"weights")
    s.store.set_json("segmenter", {"kind": "learned", "model_id": mid})
    s.store.set_meta("informative_weights", "atrous:abc123")
    s.store.set_json("live", {"address": "tcp/127.0.0.1:7447", "sonar_topic": "sonar"})
    s.close()
    r = salvage(src, tmp_path / "b.sonardesk")
    assert r["tables"]["settings"]["lost"] == 0 and r["lost_rows"] == 0
    with Session.open(tmp_path / "b.sonardesk") as t:
        assert t.store.get_json("segmenter") == {"kind": "learned", "model_id": mid}
        assert t.store.get_meta("informative_weights") == "atrous:abc123"
        assert t.store.get_json("live")["address"] == "tcp/127.0.0.1:7447"
    c = sqlite3.connect(src)
    c.execute("DELETE FROM models WHERE id=?", (mid,))          # the model's row is lost
    c.commit()
    c.close()
    r = salvage(src, tmp_path / "c.sonardesk")
    assert r["tables"]["settings"]["lost"] == 1 and "peak rule" in r["tables"]["settings"]["notes"][0]
    with Session.open(tmp_path / "c.sonardesk") as t:
        assert json.loads(t.store.get_meta("segmenter")) == {"kind": "peak"}
