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


def train(model: nn.Module, x: np.ndarray, y: np.ndarray, epochs: int = 12, batch: int = 32, lr: float = 3e-3,
          seed: int = 0, augment_data: bool = True, progress=None) -> TrainResult:
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    y = np.asarray(y, np.float32)
    pos = max(float(y.mean()), 1e-3)
    loss_fn = nn.BCEWithLogitsLoss(pos_weight=torch.tensor((1 - pos) / pos))   # class balancing
    opt = torch.optim.Adam(model.parameters(), lr=lr, weight_decay=1e-4)
    n = len(x)
    steps = epochs * ((n + batch - 1) // batch)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=lr, total_steps=max(steps, 1), pct_start=0.2)
    res = TrainResult(model)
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
    model.eval()
    return res


@torch.no_grad()
def predict(model: nn.Module, x: np.ndarray, batch: int = 256) -> np.ndarray:
    model.eval()
    out = [torch.sigmoid(model(torch.from_numpy(x[s:s + batch]))).numpy() for s in range(0, len(x), batch)]
    return np.concatenate(out) if out else np.zeros(0)
