"""The CNN namer learns from the chosen segmenter's own segments, with the operator's classes carried to
them: a segment takes the class of the labelled pixels it lies on at least half; one mostly off them
teaches nothing; with the peak rule chosen, the labelled segments are the training set as before."""

from __future__ import annotations

import math

import numpy as np

from sonardesk.core.segments.namer_origin import CARRIED, LABELLED, NamerOrigin
from sonardesk.core.segments.segmenter import Segment
from sonardesk.core.session import LabelSegments, LabelSource, Session

from conftest import watertank_slice


def test_the_operators_classes_are_carried_to_the_learned_segmenters_segments(tmp_path, monkeypatch):
    from sonardesk.core.io import import_folder
    from sonardesk.core.segments import segmenters
    from sonardesk.core.segments.carried_labels import carried_segments
    from sonardesk.core.segments.drawn import draw_segment
    from sonardesk.core.segments.features import FEATURE_SETS
    from sonardesk.core.segments.naming import cnn_training_set, enhanced
    from sonardesk.core.segments.pipeline import ensure_frame_segments, frame_segments
    src = watertank_slice(tmp_path, 12, start=40, step=3)
    path = tmp_path / "wt.sonardesk"
    import_folder(src, path)
    outline = [(4.0, math.radians(-4)), (4.6, math.radians(-4)), (4.6, math.radians(3)), (4.0, math.radians(3))]
    with Session.open(path) as s:
        tire = next(c for c in s.classes() if c.name == "tire")
        drawn = draw_segment(s, 4, outline)
        s.commands.push(LabelSegments([drawn], tire.id))
        other = ensure_frame_segments(s, 4)[0]                     # one of the segmenter's
        s.commands.push(LabelSegments([other.id], tire.id, LabelSource.SUGGESTED, 0.9))   # a machine's: not carried
        d = next(g for g in frame_segments(s, 4) if g.id == drawn)
        b, m = d.pixels()
        keep = np.arange(b.size) % 4 != 0                         # three quarters of the outline, and beside it
        near = Segment(np.r_[b[keep], b.max() + 1 + np.arange(5)], np.r_[m[keep], np.full(5, m[0])], (int(b[0]), int(m[0])), 1.0)
        ob, om = other.pixels()
        off = Segment(ob, om, (int(ob[0]), int(om[0])), 1.0)      # on the suggested segment only
        fake = lambda image: [near, off]                          # noqa: E731  the learned segmenter's segments
        pairs = carried_segments(s, 4, enhanced(s, 4), fake)
        assert [(g is near, c) for g, c in pairs] == [(True, "tire")]
        names = list(FEATURE_SETS["10d"])
        P0, S0, X0, y0, f0, o0 = cnn_training_set(s, names)       # the peak rule chosen: the labelled segments
        assert list(y0) == ["tire"] and list(f0) == [4] and o0 == NamerOrigin(LABELLED, None, 1)
        monkeypatch.setattr(segmenters, "chosen", lambda session: {"kind": "learned", "model_id": 1})
        monkeypatch.setattr(segmenters, "segmenter_for_session", lambda session, params=None: fake)
        P, S, X, y, f, o = cnn_training_set(s, names)
        assert list(y) == ["tire"] and list(f) == [4] and X.shape == (1, len(names))
        assert o == NamerOrigin(CARRIED, 1, 1)                  # stored with the model (tests/test_namer_origin.py)
        assert np.isclose(np.exp(S[0, 0]) - 1, near.bbox[1] - near.bbox[0])    # the carried segment's box, not the outline's
        assert not np.isclose(S[0, 0], S0[0, 0])
        assert list(cnn_training_set(s, names, carry=False)[3]) == ["tire"]
        monkeypatch.setattr(segmenters, "segmenter_for_session", lambda session, params=None: lambda image: [off])
        got = cnn_training_set(s, names)                          # nothing carried: the labelled segments stay
        assert list(got.classes) == ["tire"] and got.origin.segments == LABELLED
