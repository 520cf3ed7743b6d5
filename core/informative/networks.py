"""Informative-frame networks (section IV-B of the active-labelling paper) and the CNN baselines (V-C.1).

Input: one channel, INPUT_SIZE x INPUT_SIZE (see data.py). Output: one logit; n_info = sigmoid(logit).
Families compared in the paper:
- "atrous": a standard first convolution, then dilated convolutions with a large rate, so non-local
  context is seen from the second layer on (Fig. 6);
- "combined": a standard CNN and an atrous network joined at one shared dense layer;
- "multirate": several dilation rates side by side in one layer (as in Chen et al.).
Baselines: "kim2" (the two-layer CNN of Kim et al.) and "cnn3" (three layers).
"""

from __future__ import annotations

from ..errors import NotFound

import torch
from torch import nn

INPUT_SIZE = 96


def _conv(cin, cout, k=3, d=1):
    return nn.Sequential(nn.Conv2d(cin, cout, k, padding=d * (k // 2), dilation=d), nn.BatchNorm2d(cout), nn.ReLU())


class AtrousNet(nn.Module):
    def __init__(self, filters: int = 16, kernel: int = 3, dilation: int = 4, layers: int = 3, dense: int = 64):
        super().__init__()
        mods = [_conv(1, filters, kernel), nn.MaxPool2d(2)]
        c = filters
        for i in range(layers - 1):
            mods += [_conv(c, c * 2, kernel, dilation if i == 0 else max(dilation // 2, 1)), nn.MaxPool2d(2)]
            c *= 2
        self.features = nn.Sequential(*mods, nn.AdaptiveMaxPool2d(4), nn.Flatten())
        self.head = nn.Sequential(nn.Linear(c * 16, dense), nn.ReLU(), nn.Dropout(0.3), nn.Linear(dense, 1))

    def forward(self, x):
        return self.head(self.features(x)).squeeze(-1)


class PlainCNN(nn.Module):
    """Kim et al.'s two-layer CNN (layers=2) and the three-layer variant (layers=3)."""

    def __init__(self, layers: int = 2, filters: int = 16, kernel: int = 5, dense: int = 64):
        super().__init__()
        mods, c = [], 1
        for i in range(layers):
            mods += [_conv(c, filters * 2**i, kernel), nn.MaxPool2d(2)]
            c = filters * 2**i
        self.features = nn.Sequential(*mods, nn.AdaptiveMaxPool2d(4), nn.Flatten())
        self.head = nn.Sequential(nn.Linear(c * 16, dense), nn.ReLU(), nn.Dropout(0.3), nn.Linear(dense, 1))

    def forward(self, x):
        return self.head(self.features(x)).squeeze(-1)


class CombinedNet(nn.Module):
    def __init__(self, dense: int = 64, **kw):
        super().__init__()
        self.cnn = PlainCNN(layers=3, **{k: v for k, v in kw.items() if k in ("filters",)})
        self.atrous = AtrousNet(**{k: v for k, v in kw.items() if k in ("filters", "dilation", "kernel")})
        n = self.cnn.head[0].in_features + self.atrous.head[0].in_features
        self.head = nn.Sequential(nn.Linear(n, dense), nn.ReLU(), nn.Dropout(0.3), nn.Linear(dense, 1))

    def forward(self, x):
        return self.head(torch.cat([self.cnn.features(x), self.atrous.features(x)], 1)).squeeze(-1)


class MultiRate(nn.Module):
    def __init__(self, cin, cout, rates=(1, 2, 4, 8)):
        super().__init__()
        self.branches = nn.ModuleList(_conv(cin, cout // len(rates), 3, r) for r in rates)

    def forward(self, x):
        return torch.cat([b(x) for b in self.branches], 1)


class MultiRateNet(nn.Module):
    def __init__(self, filters: int = 16, dense: int = 64, rates=(1, 2, 4, 8)):
        super().__init__()
        self.features = nn.Sequential(_conv(1, filters), nn.MaxPool2d(2), MultiRate(filters, filters * 2, rates),
                                      nn.MaxPool2d(2), MultiRate(filters * 2, filters * 4, rates), nn.MaxPool2d(2),
                                      nn.AdaptiveMaxPool2d(4), nn.Flatten())
        self.head = nn.Sequential(nn.Linear(filters * 4 * 16, dense), nn.ReLU(), nn.Dropout(0.3), nn.Linear(dense, 1))

    def forward(self, x):
        return self.head(self.features(x)).squeeze(-1)


ARCHITECTURES = {
    "atrous": AtrousNet,
    "combined": CombinedNet,
    "multirate": MultiRateNet,
    "kim2": lambda **kw: PlainCNN(layers=2, **kw),
    "cnn3": lambda **kw: PlainCNN(layers=3, **kw),
}


def build(name: str, **hparams) -> nn.Module:
    try:
        return ARCHITECTURES[name](**hparams)
    except KeyError:
        raise NotFound(f"unknown network {name!r}; known: {', '.join(ARCHITECTURES)}") from None
