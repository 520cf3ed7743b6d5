"""Scoring frames with a trained network: n_info per frame, weights stored as safetensors (no code)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from safetensors.torch import save_file

from ..errors import Cancelled, InputError
from ..io.safetensors_meta import header_metadata
from ..session.provenance import WeightsId
from ..session.session import Session
from .data import prepare, prepare_many
from .networks import build

DEFAULT_WEIGHTS = "weights/atrous.safetensors"


def _metadata_of(arch: str, hparams: dict, meta: dict | None) -> dict:
    return {"arch": arch, "hparams": json.dumps(hparams), "meta": json.dumps(meta or {})}


def save_weights(model, arch: str, hparams: dict, path, meta: dict | None = None) -> None:
    save_file(model.state_dict(), str(path), metadata=_metadata_of(arch, hparams, meta))


def weights_bytes(model, arch: str, hparams: dict, meta: dict | None = None) -> bytes:
    """The safetensors file save_weights would write, as bytes (to keep inside a session)."""
    from safetensors.torch import save
    return save({k: v.contiguous() for k, v in model.state_dict().items()}, metadata=_metadata_of(arch, hparams, meta))


def calibrate(model, x_val: np.ndarray, y_val: np.ndarray) -> tuple[float, float]:
    """Platt scaling on held-out frames: n_info = sigmoid(a * logit + b), so that thresholds such as the
    paper's T_info = 0.99 mean a calibrated confidence rather than whatever the class weighting left."""
    return platt(logits_of(model, x_val), y_val)


def logits_of(model, x: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        return torch.cat([model(torch.from_numpy(x[s:s + 256])) for s in range(0, len(x), 256)]).numpy()


def platt(logits: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """(a, b) of the logistic fit of y on the logits (calibrate, from logits already computed)."""
    from sklearn.linear_model import LogisticRegression
    lr = LogisticRegression(C=100.0).fit(np.asarray(logits)[:, None], np.asarray(y).astype(int))
    return float(lr.coef_[0, 0]), float(lr.intercept_[0])


def suggest_t_info(scores: np.ndarray, y: np.ndarray, precision: float = 0.9) -> float:
    """The lowest threshold whose precision on labelled frames reaches `precision` (for the queue's T_info)."""
    from sklearn.metrics import precision_recall_curve
    p, r, th = precision_recall_curve(y.astype(int), scores)
    ok = np.flatnonzero(p[:-1] >= precision)
    return float(th[ok[0]]) if ok.size else float(th[-1]) if th.size else 0.99


def _model_from(sd: dict, md: dict, where: str):
    if "arch" not in md:
        raise InputError(f"{where}: weights carry no architecture")
    model = build(md["arch"], **json.loads(md.get("hparams", "{}")))
    try:
        model.load_state_dict(sd)
    except RuntimeError as e:
        raise InputError(f"{where}: weights do not fit a {md['arch']} network ({str(e).splitlines()[0]})") from None
    model.eval()
    return model


def load_weights_bytes(data: bytes, where: str):
    """(model, arch, meta) from the bytes of a safetensors file: tensors and strings only, no code runs."""
    from safetensors.torch import load as load_bytes
    try:
        sd = load_bytes(data)
        md = header_metadata(data)
    except Exception as e:
        raise InputError(f"{where}: not a SonarDesk weights file ({type(e).__name__})") from None
    return _model_from(sd, md, where), md.get("arch"), json.loads(md.get("meta", "{}"))




def load_weights(path):
    """(model, arch, meta). safetensors holds tensors and strings only: loading cannot run code."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(2, "no such file", str(path))
    return load_weights_bytes(path.read_bytes(), str(path))


def default_weights_path() -> Path:
    from sonardesk.resources import path
    return path(DEFAULT_WEIGHTS)


class FrameScorer:
    """n_info per frame from one set of weights; `weights` (name + SHA-256) keys every score it writes."""

    def __init__(self, model, name: str = "atrous", calibration: tuple[float, float] = (1.0, 0.0),
                 weights: WeightsId | None = None):
        self.model = model
        self.name = name
        self.a, self.b = calibration
        self.weights = weights or _state_id(model, name)
        self.meta: dict = {}
        torch.set_num_threads(2)

    @classmethod
    def from_bytes(cls, data: bytes, origin: str, where: str | None = None) -> "FrameScorer":
        model, arch, meta = load_weights_bytes(data, where or origin)
        scorer = cls(model, arch, tuple(meta.get("calibration", (1.0, 0.0))), WeightsId.of_bytes(arch, data, origin))
        scorer.meta = meta                 # what the weights say of themselves (suggested_t_info, their dives)
        return scorer

    @classmethod
    def load(cls, path=None) -> "FrameScorer":
        p = Path(path) if path else default_weights_path()
        if not p.exists():
            raise FileNotFoundError(2, "no such file", str(p))
        return cls.from_bytes(p.read_bytes(), "bundled" if path is None else str(p), str(p))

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
        """Score every frame, storing each batch as it is done. Cancelled: what was scored is kept, the
        rest stays unscored (NaN), and Cancelled says how far it got. Never a made-up 0."""
        n = len(session)
        out = np.full(n, np.nan)
        for s in range(0, n, batch):
            idx = np.arange(s, min(s + batch, n))
            out[idx] = self.score_frames(session.frames[int(i)] for i in idx)
            session.set_scores(self.weights, idx, out[idx])
            if progress is not None and progress(int(idx[-1]) + 1, n) is False and idx[-1] + 1 < n:
                raise Cancelled(f"scoring cancelled: {idx[-1] + 1} of {n} frames scored and kept "
                                f"(by {self.weights.label}); the rest stay unscored")
        return out


def _state_id(model, name: str) -> WeightsId:
    """Weights made in memory (just trained): hashed from their tensors as safetensors would save them."""
    from safetensors.torch import save
    return WeightsId.of_bytes(name, save({k: v.contiguous() for k, v in model.state_dict().items()}), "in memory")
