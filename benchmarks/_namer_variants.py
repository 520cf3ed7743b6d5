"""Training segments for the namers at more than one threshold of the learned segmenter: the segments a
namer meets on frames the segmenter never saw are rougher than those of its own training frames
(bench_learned_segmenter.py --namer-threshold-delta D). The learned segmenter's probability map is cut
again at its threshold +-D on the namers' training frames; each new segment (cells not already taken
at the threshold itself) is labelled from the mask as the rest are. The test frames and classes stay as
they were, so the held-out figures compare like with like."""

from __future__ import annotations

import numpy as np


def with_threshold_variants(base, s, frames, images, masks, seg, names_map, delta: float, test_fraction: float,
                            describe):
    """base (SegmentData) with the variant segments of its training frames appended; describe(frame index,
    image, segments) -> (features rows, patches, scales) as the bench describes its own."""
    from sonardesk.core.segments.features import FEATURE_SETS, feature_matrix
    from sonardesk.core.segments.held_out import SegmentData, split_by_frame
    from sonardesk.core.segments.learned import components
    from sonardesk.core.segments.recall import mask_class
    tr, _ = split_by_frame(base.frames, test_fraction)
    train_frames = set(base.frames[tr].tolist())
    classes = set(base.y.tolist())
    thresholds = [t for t in (seg.threshold - delta, seg.threshold + delta) if 0.05 < t < 0.99]
    F, P, S, y, fr = [], [], [], [], []
    for i, im, m in zip(frames, images, masks):
        if i not in train_frames:
            continue
        prob = seg.probability(im)
        seen = {(g.bins.tobytes(), g.beams.tobytes()) for g in components(prob, seg.threshold, seg.min_px)}
        keep = []
        for t in thresholds:
            for g in components(prob, t, seg.min_px):
                key = (g.bins.tobytes(), g.beams.tobytes())
                if key in seen:
                    continue
                seen.add(key)
                k = mask_class(m, g.bins, g.beams)
                if k is not None and names_map[k] in classes:
                    keep.append((g, names_map[k]))
        if keep:
            f_, p_, s_ = describe(i, im, [g for g, _ in keep])
            F += f_
            P.append(p_)
            S.append(s_)
            y += [c for _, c in keep]
            fr += [i] * len(keep)
    if not y:
        return base, 0
    names = list(FEATURE_SETS["10d"])
    extra = SegmentData(feature_matrix(F, names), np.array(y), np.array(fr), names, np.concatenate(P), np.concatenate(S))
    joined = SegmentData(np.concatenate([base.X, extra.X]), np.concatenate([base.y, extra.y]),
                         np.concatenate([base.frames, extra.frames]), names,
                         np.concatenate([base.patches, extra.patches]), np.concatenate([base.scale, extra.scale]))
    return joined, len(y)
