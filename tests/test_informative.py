"""Informative-frame networks and the proposal queue: shapes and dilation, training, AP, policies, weights."""

import numpy as np
import pytest
import torch
from sklearn.metrics import average_precision_score

from sonardesk.core.informative.data import augment, prepare, prepare_many
from sonardesk.core.informative.dct_baseline import DCTClassifier, dct_features
from sonardesk.core.informative.networks import ARCHITECTURES, INPUT_SIZE, AtrousNet, build
from sonardesk.core.informative.scoring import FrameScorer, load_weights, save_weights
from sonardesk.core.informative.training import predict, train
from sonardesk.core.proposal.policy import EveryInformative, InformationGreedy, RandomProposal, Subsample, make_policy


@pytest.mark.parametrize("name", list(ARCHITECTURES))
def test_network_shapes(name):
    m = build(name)
    out = m(torch.zeros(3, 1, INPUT_SIZE, INPUT_SIZE))
    assert out.shape == (3,)


def test_atrous_dilates_from_the_second_convolution():
    m = AtrousNet(dilation=4)
    convs = [x for x in m.modules() if isinstance(x, torch.nn.Conv2d)]
    assert convs[0].dilation == (1, 1) and convs[1].dilation == (4, 4)
    # receptive field: one output of the second conv sees (3-1)*4+1 = 9 pixels of its input across
    x = torch.zeros(1, 16, 20, 20)
    x[0, :, 10, 10] = 1
    y = convs[1](x)
    nz = torch.nonzero(y[0, 0] != y[0, 0, 0, 0])
    assert (nz[:, 0].max() - nz[:, 0].min()) == 8


def _toy(n=160, seed=0):
    rng = np.random.default_rng(seed)
    frames, y = [], []
    for i in range(n):
        a = rng.gamma(1.0, 100.0, (120, 96))
        inf = i % 2 == 0
        if inf:   # a bright X of 5 features
            for k in range(-20, 21):
                for dx in (k, -k):
                    a[60 + k, 48 + dx // 2] += 3000
        frames.append(a.astype(np.uint16))
        y.append(int(inf))
    return prepare_many(frames), np.array(y)


def test_training_decreases_loss_and_learns():
    import torch
    x, y = _toy()
    torch.manual_seed(0)                  # the initial weights: not whatever earlier tests left in torch's RNG
    m = build("atrous", filters=8, dense=16)
    r = train(m, x, y, epochs=6, batch=16, seed=0)
    assert r.losses[-1] < r.losses[0] * 0.8
    p = predict(m, x)
    assert average_precision_score(y, p) > 0.9


def test_average_precision_matches_sklearn():
    from sonardesk.core.informative.experiment import fit_predict
    x, y = _toy(80, seed=1)
    p = fit_predict("dct", x[:60], y[:60], x[60:], seed=0, epochs=1)
    assert p.shape == (20,) and np.all((p >= 0) & (p <= 1))
    ap = average_precision_score(y[60:], p)
    # AP from its definition: mean precision at each positive, ranked by score
    order = np.argsort(-p)
    hits = y[60:][order]
    prec = np.cumsum(hits) / np.arange(1, len(hits) + 1)
    assert ap == pytest.approx(np.sum(prec * hits) / hits.sum())


def test_one_run_of_table_ii_repeats_alone():
    """A run's network starts from its own seed, not from wherever the runs before it left torch's
    generator: run 1 alone gives what it gives after run 0."""
    import torch
    from sonardesk.core.informative.experiment import fit_predict
    x, y = _toy(40, seed=2)
    after = (fit_predict("kim2", x[:30], y[:30], x[30:], seed=0, epochs=1),
             fit_predict("kim2", x[:30], y[:30], x[30:], seed=1, epochs=1))[1]
    torch.manual_seed(1234)
    torch.rand(100)
    alone = fit_predict("kim2", x[:30], y[:30], x[30:], seed=1, epochs=1)
    assert np.array_equal(after, alone)


def test_a_network_trained_on_a_team_s_frames_is_calibrated_on_its_latest_frames():
    """The latest fifth of each session's labelled frames (by frame index, never a random draw) is held
    back: the network never trains on it; calibration and the suggested T_info come from it, and the
    queue takes that T_info with persist 1 for those weights."""
    from sonardesk.core.informative.fit import fit_frame_scorer, latest_frames
    from sonardesk.core.proposal.queue_defaults import queue_defaults
    frames = np.r_[np.arange(100, 140)[::-1], np.arange(0, 60, 3)]
    groups = np.r_[np.zeros(40, int), np.ones(20, int)]
    m = latest_frames(frames, groups)
    assert set(frames[m & (groups == 0)]) == set(range(132, 140)) and set(frames[m & (groups == 1)]) == {48, 51, 54, 57}
    x, y = _toy(60, seed=3)
    f = fit_frame_scorer(x, y, frames, groups, arch="kim2", epochs=2)
    assert f.held_back == 12 and f.calibration != (1.0, 0.0)
    assert f.suggested_t_info is not None and 0.0 < f.suggested_t_info < 1.0
    meta = f.meta()
    assert "by frame index" in meta["held_back_rule"]
    q = queue_defaults("0" * 64, meta)
    assert (q.t_info, q.persist, q.source) == (f.suggested_t_info, 1, "weights")
    one_class = fit_frame_scorer(x, np.where(m, 0, y), frames, groups, arch="kim2", epochs=1)   # nothing to measure
    assert one_class.held_back == 0 and "suggested_t_info" not in one_class.meta()


def test_a_dead_start_is_trained_again_from_fresh_weights():
    """A network whose dense layer is silent for every frame gives every frame one score and cannot learn
    (Table II's atrous run 1 did so); training sees it and starts again, and a living start is untouched."""
    import torch
    from sonardesk.core.informative.networks import build
    from sonardesk.core.informative.training import collapsed, predict, train
    x, y = _toy(40, seed=4)
    torch.manual_seed(0)
    dead = build("kim2")
    with torch.no_grad():
        dead.head[0].weight.zero_()
        dead.head[0].bias.fill_(-1.0)          # ReLU(-1) = 0 for every frame: nothing flows back
    probe = torch.from_numpy(x)
    assert collapsed(dead, probe)
    r = train(dead, x, y, epochs=2, seed=0)
    assert r.restarts == 1 and not collapsed(dead, probe) and np.ptp(predict(dead, x)) > 0.01
    torch.manual_seed(0)
    a = build("kim2")
    ra = train(a, x, y, epochs=2, seed=0)
    assert ra.restarts == 0 and not collapsed(a, probe)


def test_dct_features_are_the_orthonormal_dct():
    x = np.random.default_rng(0).normal(size=(2, 1, 8, 8)).astype(np.float32)
    f = dct_features(x, k=8)
    M, p = 8, np.arange(8)
    alpha = np.where(p == 0, np.sqrt(1 / M), np.sqrt(2 / M))
    C = alpha[:, None] * np.cos(np.pi * (2 * p[None, :] + 1) * p[:, None] / (2 * M))   # Eq. 4-6
    B = C @ x[0, 0] @ C.T
    assert np.allclose(np.expm1(f[0]).reshape(8, 8), np.abs(B), atol=1e-4)


def test_augment_keeps_shape_and_changes_values():
    x, _ = _toy(4)
    a = augment(x, np.random.default_rng(0))
    assert a.shape == x.shape and not np.allclose(a, x)


def test_weights_load_safely(tmp_path):
    m = build("atrous", filters=8)
    p = tmp_path / "w.safetensors"
    save_weights(m, "atrous", {"filters": 8}, p, {"note": "test"})
    m2, arch, meta = load_weights(p)
    x = torch.randn(2, 1, INPUT_SIZE, INPUT_SIZE)
    m.eval()
    assert arch == "atrous" and meta["note"] == "test" and torch.allclose(m(x), m2(x))
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(b"\x80\x04\x95 pickle, not tensors")
    with pytest.raises(ValueError, match="not a SonarDesk weights file"):
        load_weights(bad)


def test_bundled_weights_score_fast_enough_to_load():
    sc = FrameScorer.load()
    v = sc.score_one(np.random.default_rng(0).integers(0, 3000, (400, 256)).astype(np.uint16))
    assert 0.0 <= v <= 1.0


def _stream(scores, dt_s=0.05):
    return [(i, int(1e9 + i * dt_s * 1e9), s) for i, s in enumerate(scores)]


def test_information_greedy_thresholds_motion_clearing_and_stop():
    pol = InformationGreedy(t_info=0.9, t_motion_s=2.0, n_thresh=2)
    scores = [0.5] * 10 + [0.95, 0.97, 0.92] + [0.1] * 10
    for f, t, s in _stream(scores)[:13]:
        pol.offer(f, t, s)
    assert [c.frame for c in pol.candidates] == [10, 11, 12]     # only frames >= T_info
    c = pol.propose()
    assert c.frame == 11 and pol.candidates == []               # the best, then the set is cleared
    pol.result(True)
    for f, t, s in _stream([0.99] * 80)[13:50]:                  # within T_motion (2 s = 40 frames) of t(11)
        pol.offer(f, t, s)
    assert pol.candidates and min(c.frame for c in pol.candidates) >= 51 - 0 or pol.candidates == []
    pol.candidates.clear()
    for f, t, s in _stream([0.99] * 80)[13:80]:
        pol.offer(f, t, s)
    assert min(c.frame for c in pol.candidates) == 51             # 2.0 s after frame 11
    pol.propose()
    pol.result(True)
    assert pol.stopped.startswith("N_thresh")
    assert pol.propose() is None


def test_a_score_must_persist_to_make_a_candidate():
    """persist 2: a single frame above T_info (clutter lit by one ping) is no candidate; a run is, from its
    second frame on. persist 1 is the paper's rule and takes the single frame."""
    scores = [0.2, 0.95, 0.2, 0.2, 0.9, 0.96, 0.93, 0.2]
    paper, held = InformationGreedy(t_info=0.8, t_motion_s=0.0), InformationGreedy(t_info=0.8, t_motion_s=0.0, persist=2)
    for f, t, s in _stream(scores):
        paper.offer(f, t, s)
        held.offer(f, t, s)
    assert [c.frame for c in paper.candidates] == [1, 4, 5, 6]
    assert [c.frame for c in held.candidates] == [5, 6]
    first = InformationGreedy(t_info=0.8, t_motion_s=0.0, persist=3)
    for f, t, s in _stream([0.9, 0.9, 0.9]):
        first.offer(f, t, s)
    assert [c.frame for c in first.candidates] == [2]            # the stream's first frames have no history


def test_the_queue_defaults_belong_to_the_bundled_weights():
    """The tuned pair applies to the weights it was tuned for (their SHA-256 is in the file: retrained
    weights without tools/tune_queue.py fail here); other weights keep their own suggested T_info and the
    paper's rule."""
    import json
    from sonardesk.core.proposal.queue_defaults import queue_defaults, queue_file
    q = queue_defaults()
    stored = json.loads(queue_file().read_text())
    assert q.source == "tuned" and (q.t_info, q.persist) == (stored["t_info"], stored["persist"])
    assert stored["chosen"]["annotated"] >= stored["weights_suggested_t_info"]["annotated"]
    other = queue_defaults("0" * 64, {"suggested_t_info": 0.8})
    assert (other.t_info, other.persist, other.source) == (0.8, 1, "weights")
    assert queue_defaults("0" * 64, {}).t_info == 0.99


def test_a_damaged_queue_file_is_named(monkeypatch, tmp_path):
    from sonardesk.core.errors import InputError
    from sonardesk.core.proposal import queue_defaults as qd
    bad = tmp_path / "atrous.queue.json"
    bad.write_text('{"weights_sha256": "ab", "t_info": ')
    monkeypatch.setattr(qd, "queue_file", lambda: bad)
    with pytest.raises(InputError, match="atrous.queue.json: not a queue file"):
        qd.queue_defaults("ab", {})


def test_rejected_proposals_do_not_count_and_end_of_stream():
    pol = InformationGreedy(t_info=0.5, t_motion_s=0.0, n_thresh=3)
    pol.offer(0, 0, 0.9)
    pol.propose()
    pol.result(False)
    assert pol.annotated == 0 and pol.stopped is None
    pol.end_of_stream()
    assert pol.stopped == "end of the stream"


def test_baseline_policies():
    for cls, kw in ((EveryInformative, {"t_info": 0.5}), (Subsample, {"every": 3}), (RandomProposal, {"rate": 1.0})):
        pol = cls(**kw)
        pol.offer(3, 0, 0.7)
        assert pol.propose().frame == 3
    with pytest.raises(KeyError, match="unknown policy"):
        make_policy("nope")


def test_scripted_operator_runs_the_queue(sim_pool_x, tmp_path):
    import shutil
    from sonardesk.core.proposal.scripted_operator import ScriptedOperator, run_queue
    from sonardesk.core.session import Session
    from sonardesk.core.session.ground_truth import GroundTruth
    p = tmp_path / "q.sonardesk"
    shutil.copy(sim_pool_x, p)
    with Session.open(p) as s:
        truth = GroundTruth(s).informative().astype(float)
        pol = InformationGreedy(t_info=0.5, t_motion_s=0.5, n_thresh=3)
        r = run_queue(s, pol, ScriptedOperator(delay_s=0.3, seed=1), truth)
        assert r["proposed"] >= 1 and r["stopped"]
        annotated = s.annotated_frames()
        assert len(annotated) == r["annotated"]
        for f in annotated:
            feats = s.features(f)
            assert 3 <= len(feats) <= 6
            gt = {ft["object"] * 100 + ft["id"]: ft for ft in GroundTruth(s).frame(f)["features"]}
            for fid, rr, th in feats:
                assert abs(rr - gt[fid]["r"]) < 0.2 and abs(th - gt[fid]["theta"]) < 0.05
        times = [q["proposed_at_s"] for q in r["proposals"]]
        assert all(b - a >= 0.3 - 1e-9 for a, b in zip(times, times[1:]))   # the operator's delay


def test_candidates_stay_bounded_when_nobody_takes_proposals():
    """An unattended live dive: N never grows past max_candidates; the most informative and, among
    equals, the newest views are the ones kept, and a later Ready proposes the best of them."""
    from sonardesk.core.proposal.policy import InformationGreedy
    pol = InformationGreedy(t_info=0.5, t_motion_s=0.0, max_candidates=50)
    rng = np.random.default_rng(0)
    scores = rng.uniform(0.5, 1.0, 5000)
    scores[1234] = 1.0
    for i, sc in enumerate(scores):
        pol.offer(i, int(i * 5e7), float(sc))
        assert len(pol.candidates) <= 50
    kept = sorted(c.score for c in pol.candidates)
    assert kept[0] >= np.sort(scores)[-50] - 1e-12
    assert pol.propose().frame == 1234
