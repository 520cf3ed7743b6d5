"""Training a frame network on a team's own labelled frames, with what the queue needs to use it: the
calibration of n_info and a suggested T_info, both measured on frames the network never trained on.

Held back are the latest `hold_back` of each session's labelled frames by frame index, never a random
draw: neighbouring pings are near copies, so a random split would measure the network on frames it
has as good as seen, and the calibration and threshold would be too confident. The threshold is the
lowest with 90 % precision on those frames (scoring.suggest_t_info, as for the bundled weights); the
queue then takes it with the paper's persist 1 (proposal/queue_defaults.py). With fewer than two
classes among the held-back frames nothing is held back and nothing is suggested (the paper's 0.99).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

HOLD_BACK = 0.2


@dataclass
class FittedScorer:
    model: object
    calibration: tuple[float, float]
    suggested_t_info: float | None
    held_back: int
    losses: list[float] = field(default_factory=list)
    restarts: int = 0                  # dead starts trained again (training.train)

    def meta(self) -> dict:
        """What the weights file says of itself (read back by FrameScorer and queue_defaults)."""
        out = {"calibration": self.calibration, "held_back_frames": self.held_back, "training_restarts": self.restarts,
               "held_back_rule": f"the latest {HOLD_BACK:.0%} of each session's labelled frames, by frame index"}
        if self.suggested_t_info is not None:
            out["suggested_t_info"] = self.suggested_t_info
        return out


def latest_frames(frames: np.ndarray, groups: np.ndarray | None = None, fraction: float = HOLD_BACK) -> np.ndarray:
    """Mask of the latest `fraction` of each group's frames by frame index (at least one of a group with 5)."""
    frames = np.asarray(frames)
    groups = np.zeros(len(frames), int) if groups is None else np.asarray(groups)
    out = np.zeros(len(frames), bool)
    for g in np.unique(groups):
        idx = np.flatnonzero(groups == g)
        n = int(round(len(idx) * fraction)) if len(idx) >= 5 else 0
        if n:
            out[idx[np.argsort(frames[idx], kind="stable")[-n:]]] = True
    return out


def fit_frame_scorer(x: np.ndarray, y: np.ndarray, frames: np.ndarray, groups: np.ndarray | None = None,
                     arch: str = "atrous", epochs: int = 12, seed: int = 0, progress=None) -> FittedScorer:
    """Train on the earlier frames, calibrate and suggest T_info on the later ones (see the module)."""
    import torch
    from .networks import build
    from .scoring import logits_of, platt, suggest_t_info
    from .training import train
    y = np.asarray(y).astype(int)
    val = latest_frames(frames, groups)
    if len(set(y[val].tolist())) < 2 or len(set(y[~val].tolist())) < 2:
        val[:] = False
    torch.manual_seed(seed)
    model = build(arch)
    r = train(model, x[~val], y[~val], epochs=epochs, seed=seed, progress=progress)
    if not val.any():
        return FittedScorer(model, (1.0, 0.0), None, 0, r.losses, r.restarts)
    logits = logits_of(model, x[val])              # one pass: the calibration and the threshold share it
    a, b = platt(logits, y[val])
    scores = 1.0 / (1.0 + np.exp(-(a * logits + b)))
    return FittedScorer(model, (a, b), round(suggest_t_info(scores, y[val]), 4), int(val.sum()), r.losses, r.restarts)
