"""Scoring frames with a trained network: n_info per frame, weights stored as safetensors (no code)."""

from __future__ import annotations

from ..errors import InputError

import json
from pathlib import Path

import numpy as np
import torch
from safetensors.torch import load_file, save_file

from ..session.session import Session
from .data import prepare, prepare_many
from .networks import build

DEFAULT_WEIGHTS = "weights/atrous.safetensors"


def save_weights(model, arch: str, hparams: dict, path, meta: dict | None = None) -> None:
    save_file(model.state_dict(), str(path), metadata={"arch": arch, "hparams": json.dumps(hparams),
                                                       "meta": json.dumps(meta or {})})


def calibrate(model, x_val: np.ndarray, y_val: np.ndarray) -> tuple[float, float]:
    """Platt scaling on held-out frames: n_info = sigmoid(a * logit + b), so that thresholds such as the
    paper's T_info = 0.99 mean a calibrated confidence rather than whatever the class weighting left."""
    from sklearn.linear_model import LogisticRegression
    with torch.no_grad():
        logits = torch.cat([model(torch.from_numpy(x_val[s:s + 256])) for s in range(0, len(x_val), 256)]).numpy()
    lr = LogisticRegression(C=100.0).fit(logits[:, None], y_val.astype(int))
    return float(lr.coef_[0, 0]), float(lr.intercept_[0])


def suggest_t_info(scores: np.ndarray, y: np.ndarray, precision: float = 0.9) -> float:
    """The lowest threshold whose precision on labelled frames reaches `precision` (for the queue's T_info)."""
    from sklearn.metrics import precision_recall_curve
    p, r, th = precision_recall_curve(y.astype(int), scores)
    ok = np.flatnonzero(p[:-1] >= precision)
    return float(th[ok[0]]) if ok.size else float(th[-1]) if th.size else 0.99


def load_weights(path):
    """(model, arch, meta). safetensors holds tensors and strings only: loading cannot run code."""
    from safetensors import safe_open
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(2, "no such file", str(path))
    try:
        with safe_open(str(path), "pt") as f:
            md = f.metadata() or {}
        sd = load_file(str(path))
    except Exception as e:
        raise InputError(f"{path}: not a SonarDesk weights file ({type(e).__name__})") from None
    if "arch" not in md:
        raise InputError(f"{path}: weights carry no architecture")
    model = build(md["arch"], **json.loads(md.get("hparams", "{}")))
    model.load_state_dict(sd)
    model.eval()
    return model, md["arch"], json.loads(md.get("meta", "{}"))


def default_weights_path() -> Path:
    from sonardesk.resources import path
    return path(DEFAULT_WEIGHTS)


class FrameScorer:
    def __init__(self, model, name: str = "atrous", calibration: tuple[float, float] = (1.0, 0.0)):
        self.model = model
        self.name = name
        self.a, self.b = calibration
        torch.set_num_threads(2)

    @classmethod
    def load(cls, path=None) -> "FrameScorer":
        model, arch, meta = load_weights(path or default_weights_path())
        return cls(model, arch, tuple(meta.get("calibration", (1.0, 0.0))))

    @torch.no_grad()
    def score_one(self, intensity: np.ndarray) -> float:
        x = torch.from_numpy(prepare(intensity)[None, None])
        return float(torch.sigmoid(self.a * self.model(x) + self.b)[0])

    @torch.no_grad()
    def score_frames(self, frames) -> np.ndarray:
        x = prepare_many(frames)
        self.model.eval()
        out = [torch.sigmoid(self.a * self.model(torch.from_numpy(x[s:s + 256])) + self.b).numpy()
               for s in range(0, len(x), 256)]
        return np.concatenate(out) if out else np.zeros(0)

    def score_session(self, session: Session, batch: int = 64, progress=None) -> np.ndarray:
        n = len(session)
        out = np.zeros(n)
        for s in range(0, n, batch):
            idx = list(range(s, min(s + batch, n)))
            out[idx] = self.score_frames(session.frames[i] for i in idx)
            if progress is not None and progress(idx[-1] + 1, n) is False:
                break
        session.set_scores(self.name, np.arange(n), out)
        return out
