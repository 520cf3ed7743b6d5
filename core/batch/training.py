"""Training sets drawn from a whole campaign: the labelled segments of many sessions gathered into one
(features are stored results, so this reads, it does not recompute). Each sample keeps which session and
frame it came from; frame numbers are offset per session so that blocks of frames never straddle two
dives when a split is made (held-out means held out)."""

from __future__ import annotations

import numpy as np

from ..errors import InputError

SESSION_STRIDE = 10**9        # frame offset per session in the returned frame numbers


def campaign_training_set(paths: list[str], names: list[str]) -> tuple[np.ndarray, list[str], np.ndarray, list[dict]]:
    """(X, y, frames offset per session, per-session counts). A session that cannot be read is an error
    naming it: a training set silently missing a dive is worse than none."""
    from ..segments.pipeline import labelled_training_set, training_frames
    from ..session import Session
    Xs, ys, fs, counts = [], [], [], []
    for k, p in enumerate(map(str, paths)):
        with Session.open(p, check=False) as s:
            X, y, _ = labelled_training_set(s, names)
            frames = training_frames(s)
        counts.append({"session": p, "segments": int(len(y))})
        if len(y):
            Xs.append(X)
            ys += list(y)
            fs.append(np.asarray(frames, np.int64) + k * SESSION_STRIDE)
    if len(ys) < 4:
        raise InputError(f"{len(paths)} session(s) hold only {len(ys)} labelled segments; label some first")
    return np.vstack(Xs), ys, np.concatenate(fs), counts
