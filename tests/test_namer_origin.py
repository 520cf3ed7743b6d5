"""A CNN namer remembers which segments it learned from (the labelled ones, or a learned segmenter's
with the classes carried), and the session says when the segmenter chosen now makes other segments:
a namer taught on one segmenter's segments names another's worse (74 % against 88 % per class on the
real watertank frames), so the operator is asked to train it again."""

from __future__ import annotations

import json

import numpy as np

from sonardesk.core.segments.learned import KIND as SEGMENTER
from sonardesk.core.segments.namer_origin import CARRIED, LABELLED, NamerOrigin, namer_mismatch, origin_of

from conftest import tiny_cnn


def test_the_origin_is_a_typed_value_stored_with_the_model():
    o = NamerOrigin(CARRIED, 7, 412)
    assert NamerOrigin.from_dict(json.loads(json.dumps(o.to_dict()))) == o
    assert NamerOrigin.from_dict(NamerOrigin(LABELLED, None, 9).to_dict()) == NamerOrigin(LABELLED, None, 9)
    assert "learned segmenter #7" in o.describe() and "412" in o.describe()
    for old in (None, {}, {"segments": "guessed"}, "labelled"):       # stored before origins, or by another program
        assert NamerOrigin.from_dict(old) is None
    assert origin_of({"metrics": {}}) is None


def test_the_session_says_when_the_cnn_namer_learned_from_other_segments(empty_session, capsys):
    from sonardesk.app.cli import main
    from sonardesk.core.segments.classifier import ClassifierConfig, SegmentClassifier
    from sonardesk.core.segments.pipeline import save_model
    from sonardesk.core.segments.segmenters import choose
    s = empty_session
    assert namer_mismatch(s) is None                                  # no namer at all
    cnn = tiny_cnn()
    first = save_model(s, cnn, "cnn", learned_from=NamerOrigin(LABELLED, None, 24))
    assert origin_of(s.latest_model("segment-cnn").params) == NamerOrigin(LABELLED, None, 24)
    assert namer_mismatch(s) is None                                  # labelled segments, the peak rule's: it fits
    a = s.add_model(SEGMENTER, "learned segmenter a", {"threshold": 0.5}, b"")
    b = s.add_model(SEGMENTER, "learned segmenter b", {"threshold": 0.5}, b"")
    choose(s, "learned", a)
    why = namer_mismatch(s)
    assert why and f"CNN namer #{first}" in why and "your labelled segments" in why and f"learned segmenter #{a}" in why
    carried = save_model(s, cnn, "cnn", learned_from=NamerOrigin(CARRIED, a, 30))    # trained again: it fits
    assert namer_mismatch(s) is None
    choose(s, "learned", b)
    why = namer_mismatch(s)
    assert f"#{carried}" in why and f"learned segmenter #{a}'s segments" in why and f"learned segmenter #{b}" in why
    choose(s, "peak")
    assert "the peak rule" in namer_mismatch(s)
    # the command line says it where the segmenter is chosen, and `segmenter` shows it
    s.close()
    path = str(s.path)
    assert main(["segments", "segmenter", path, "learned", "--model-id", str(a)]) == 0
    out, err = capsys.readouterr()
    assert "namer" not in json.loads(out) and err == ""             # the newest namer was carried from #a: it fits
    assert main(["segments", "segmenter", path, "learned", "--model-id", str(b)]) == 0
    out, err = capsys.readouterr()
    assert f"learned segmenter #{b}" in json.loads(out)["namer"]
    assert err.count("\n") == 1 and path in err and "--model cnn" in err
    assert main(["segments", "segmenter", path]) == 0                 # only showing: no line on stderr
    out, err = capsys.readouterr()
    assert "namer" in json.loads(out) and err == ""
    # a CNN stored before origins were recorded: flagged only when the chosen segmenter is newer than it
    from sonardesk.core.session import Session
    with Session.open(path) as s3:
        old = save_model(s3, cnn, "cnn")
        assert origin_of(s3.latest_model("segment-cnn").params) is None
        choose(s3, "learned", b)
        assert namer_mismatch(s3) is None                             # trained after #b: it may well fit
        c = s3.add_model(SEGMENTER, "learned segmenter c", {"threshold": 0.5}, b"")
        choose(s3, "learned", c)
        why = namer_mismatch(s3)
        assert why and f"CNN namer #{old} was trained before learned segmenter #{c}" in why
        choose(s3, "peak")
        assert namer_mismatch(s3) is None
    # a newer SVM is the namer now: the paper's method learns from labelled features, nothing to flag
    with Session.open(path) as s2:
        X = np.abs(np.random.default_rng(1).normal(1, 0.3, (12, 2))) + 0.1
        save_model(s2, SegmentClassifier.train(X, np.array(["tire", "bottle"] * 6), ClassifierConfig.named("2d", 2)), "svm")
        assert namer_mismatch(s2) is None


def test_live_naming_on_the_command_line_says_when_the_stored_namer_does_not_fit(tank, capsys, tmp_path):
    """`segments live` names with the session's newest namer: where that CNN learned from a learned
    segmenter's segments and the session now segments with the peak rule, the names come, and so does
    the line saying why they are worse and what to do (once, on stderr, and in the JSON)."""
    from sonardesk.app.cli import main
    from sonardesk.core.segments.pipeline import save_model
    from sonardesk.core.segments.segmenters import choose
    from sonardesk.core.session import Session
    path = str(tank)
    with Session.open(path) as s:
        a = s.add_model(SEGMENTER, "learned segmenter a", {"threshold": 0.5}, b"")
        cnn = tiny_cnn()
        save_model(s, cnn, "cnn", learned_from=NamerOrigin(CARRIED, a, 30))
        choose(s, "peak")
        assert "the peak rule" in namer_mismatch(s)
    cnn.save(tmp_path / "namer.safetensors")
    assert main(["segments", "live", path, "--frames", "0:3"]) == 0
    out, err = capsys.readouterr()
    got = json.loads(out)
    assert got["frames"] == 3 and sum(got["named"].values()) > 0 and "the peak rule" in got["namer"]
    assert err.count("\n") == 1 and path in err and "--model cnn" in err
    # a namer given on the command line is the user's choice: nothing to say
    assert main(["segments", "live", path, "--frames", "0:3", "--model", str(tmp_path / "namer.safetensors")]) == 0
    out, err = capsys.readouterr()
    assert "namer" not in json.loads(out) and err == ""
