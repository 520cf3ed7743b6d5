"""Scoring frames with a trained network: n_info per frame, weights stored as safetensors (no code)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from safetensors.torch import load_file, save_file

from ..session.session import Session
from .data import prepare, prepare_many
from .networks import build
from .training import predict

DEFAULT_WEIGHTS = "weights/atrous.safetensors"


def save_weights(model, arch: str, hparams: dict, path, meta: dict | None = None) -> None:
    save_file(model.state_dict(), str(path), metadata={"arch": arch, "hparams": json.dumps(hparams),
                                                       "meta": json.dumps(meta or {})})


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
        raise ValueError(f"{path}: not a SonarDesk weights file ({type(e).__name__})") from None
    if "arch" not in md:
        raise ValueError(f"{path}: weights carry no architecture")
    model = build(md["arch"], **json.loads(md.get("hparams", "{}")))
    model.load_state_dict(sd)
    model.eval()
    return model, md["arch"], json.loads(md.get("meta", "{}"))


def default_weights_path() -> Path:
    from sonardesk.resources import path
    return path(DEFAULT_WEIGHTS)


class FrameScorer:
    def __init__(self, model, name: str = "atrous"):
        self.model = model
        self.name = name
        torch.set_num_threads(2)

    @classmethod
    def load(cls, path=None) -> "FrameScorer":
        model, arch, _ = load_weights(path or default_weights_path())
        return cls(model, arch)

    @torch.no_grad()
    def score_one(self, intensity: np.ndarray) -> float:
        x = torch.from_numpy(prepare(intensity)[None, None])
        return float(torch.sigmoid(self.model(x))[0])

    def score_frames(self, frames) -> np.ndarray:
        return predict(self.model, prepare_many(frames))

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
