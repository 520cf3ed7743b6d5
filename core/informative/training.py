"""Training a frame scorer: class-balanced binary cross-entropy, Adam, sonar augmentations, cancellable."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn

from ..errors import Cancelled
from .data import augment


class TrainingCancelled(Cancelled):
    """The user cancelled training."""


@dataclass
class TrainResult:
    model: nn.Module
    losses: list[float] = field(default_factory=list)
    restarts: int = 0                    # dead starts trained again from fresh weights (see train)


MAX_RESTARTS = 2
RESTART_SEED = 7919                      # attempt k starts from seed + k * RESTART_SEED


def train(model: nn.Module, x: np.ndarray, y: np.ndarray, epochs: int = 12, batch: int = 32, lr: float = 3e-3,
          seed: int = 0, augment_data: bool = True, progress=None) -> TrainResult:
    """Train in place. A start whose network has died (every unit of its dense layer silent for every
    frame, so it gives one score to all frames and can never learn again: the atrous network did so
    from one of five seeds in Table II, AP 0.65 at 0.499 everywhere) is seen at the end of an epoch and
    trained again from fresh weights, at most MAX_RESTARTS times; `restarts` says how often. A start
    that lives is trained exactly as before."""
    res = TrainResult(model)
    for attempt in range(MAX_RESTARTS + 1):
        if attempt:
            torch.manual_seed(seed + attempt * RESTART_SEED)
            for m in model.modules():
                if hasattr(m, "reset_parameters"):
                    m.reset_parameters()
        res.losses, res.restarts = [], attempt
        if _train_once(model, x, y, epochs, batch, lr, seed + attempt * RESTART_SEED, augment_data, progress, res):
            break
    model.eval()
    return res


def collapsed(model: nn.Module, probe: torch.Tensor) -> bool:
    """Whether the network gives the same logit to every probe frame (a dead start)."""
    model.eval()
    with torch.no_grad():
        z = model(probe)
    model.train()
    return bool(z.numel() > 1 and float(z.max() - z.min()) <= 1e-6 * max(1.0, float(z.abs().max())))


def _train_once(model, x, y, epochs, batch, lr, seed, augment_data, progress, res: TrainResult) -> bool:
    """One attempt; False when the network died (and attempts are left to start again)."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    y = np.asarray(y, np.float32)
    pos = max(float(y.mean()), 1e-3)
    loss_fn = nn.BCEWithLogitsLoss(pos_weight=torch.tensor((1 - pos) / pos))   # class balancing
    opt = torch.optim.Adam(model.parameters(), lr=lr, weight_decay=1e-4)
    n = len(x)
    steps = epochs * ((n + batch - 1) // batch)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=lr, total_steps=max(steps, 1), pct_start=0.2)
    probe = torch.from_numpy(np.ascontiguousarray(x[:256]))
    for ep in range(epochs):
        model.train()
        order = rng.permutation(n)
        total = 0.0
        for s in range(0, n, batch):
            idx = order[s:s + batch]
            xb = augment(x[idx], rng) if augment_data else x[idx]
            opt.zero_grad()
            loss = loss_fn(model(torch.from_numpy(xb)), torch.from_numpy(y[idx]))
            loss.backward()
            opt.step()
            sched.step()
            total += float(loss.detach()) * len(idx)
        res.losses.append(total / n)
        if progress is not None and progress(ep + 1, epochs) is False:
            raise TrainingCancelled(f"training cancelled after epoch {ep + 1}")
        if res.restarts < MAX_RESTARTS and collapsed(model, probe):
            return False
    return True


@torch.no_grad()
def predict(model: nn.Module, x: np.ndarray, batch: int = 256) -> np.ndarray:
    model.eval()
    out = [torch.sigmoid(model(torch.from_numpy(x[s:s + batch]))).numpy() for s in range(0, len(x), batch)]
    return np.concatenate(out) if out else np.zeros(0)
