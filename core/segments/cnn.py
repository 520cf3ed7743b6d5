"""A learned segment classifier beside the paper's SVM: a small CNN on each segment's polar patch and mask
(patches.py), resized to its box and, with `native`, also at the frame's own pixel scale, with the box
scale and, optionally, the 10D features joined before the last layers.
`inputs="features"` is the same head on the features alone (ARACATI publishes features, not images).

Trained from the same operator labels. The last `val_fraction` of the training frames (by frame index,
never a frame on both sides) is held back to calibrate the confidence by temperature scaling (Guo et al.
2017: one scalar T on the logits minimising the held-back NLL), so a suggestion's confidence means what it
says; then (`refit`) the networks are trained again on every segment, the latest frames included.
Stored as safetensors (tensors plus a JSON header; no pickle, nothing in a model file can run).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field
from typing import Callable

import numpy as np

from ..errors import InputError
from ..io.safetensors_meta import checked_metadata
from .classifier import _transform
from .features import FEATURE_SETS
from .opencv_infer import OpenCVNet
from .patches import augment, centre, patch_channels

FORMAT = "sonardesk-segment-cnn/1"
# What the panel and `segments train --model cnn` train: an ensemble of 3. On the real watertank frames
# held out by frame (namers trained on frames 0-401, tested on 402-599), peak-rule segments, mean per
# class: one network 85.7 % (median of 5 seeds) with the box view alone, 92.1 % with the native view and
# refit; 3 members 92.0 and 92.9 % (2 seeds), 93-94 % of all segments. Learned-segmenter segments (more,
# and dimmer, objects): 84-91 % with one network, by segmenter run, 2-4 points above the box view at its
# best epoch; on one run the box view refit did better still, 92.8 % (bench_learned_segmenter.py --ablation-seeds).
PRODUCT_MEMBERS = 3
INPUTS = ("patch", "patch+features", "features")


@dataclass(frozen=True)
class CNNConfig:
    inputs: str = "patch+features"
    features: tuple[str, ...] = tuple(FEATURE_SETS["10d"])
    width: int = 16                 # channels of the first convolution (then 2x, 4x)
    epochs: int = 60
    batch: int = 64
    lr: float = 3e-3
    weight_decay: float = 1e-4
    val_fraction: float = 0.15
    members: int = 1                # an ensemble of this many (seeds seed, seed+1, ...): mean logits
    augment: bool = True
    # augmentation: random shifts (the crop inside the context patch) always; gain, speckle and the
    # bearing mirror are there but off: on the real watertank frames each cost held-out accuracy
    # (shifts alone 0.87-0.89; + gain 0.86; + mirror 0.80; + 6-look speckle 0.62)
    gain_sigma: float = 0.0         # log-normal gain between frames
    speckle_looks: float = 0.0      # Gamma speckle of this many looks (0: none)
    mirror: bool = False            # mirror in bearing
    seed: int = 0
    # a second view of each segment at the frame's own pixel scale: a window of this many frame pixels
    # around its centre (0: none). The box-scaled patch throws away texture and what is around the box
    native: int = 64
    # after the held-back segments have measured the calibration (the temperature), train again on every
    # segment for the same epochs and keep the last: the held-back frames are the latest ones, the
    # closest to what comes next. Both passes keep their last epoch, so the temperature measured on the
    # first is that of the recipe the second repeats. False: one pass, the epoch of least held-back loss.
    refit: bool = True

    def __post_init__(self):
        if self.inputs not in INPUTS:
            raise InputError(f"segment CNN: inputs must be one of {', '.join(INPUTS)} (got {self.inputs!r})")


def _net(cfg: CNNConfig, n_scalars: int, n_classes: int):
    import torch
    from torch import nn

    class SegmentNet(nn.Module):
        """conv-BN-ReLU x3 with pooling to one vector, joined with the scalars, two linear layers."""

        def __init__(self):
            super().__init__()
            w = cfg.width
            self.use_patch = cfg.inputs != "features"
            if self.use_patch:
                self.conv = nn.Sequential(
                    nn.Conv2d(in_channels(cfg), w, 3, padding=1), nn.BatchNorm2d(w), nn.ReLU(), nn.MaxPool2d(2),
                    nn.Conv2d(w, 2 * w, 3, padding=1), nn.BatchNorm2d(2 * w), nn.ReLU(), nn.MaxPool2d(2),
                    nn.Conv2d(2 * w, 4 * w, 3, padding=1), nn.BatchNorm2d(4 * w), nn.ReLU(),
                    nn.AdaptiveAvgPool2d(1), nn.Flatten())
            d = (4 * w if self.use_patch else 0) + n_scalars
            self.head = nn.Sequential(nn.Linear(d, 64), nn.ReLU(), nn.Dropout(0.2), nn.Linear(64, n_classes))

        def forward(self, x, s):
            parts = [s]
            if self.use_patch:
                parts.insert(0, self.conv(log_intensity(x)))
            return self.head(torch.cat(parts, 1))
    return SegmentNet()


def in_channels(cfg: CNNConfig) -> int:
    """The patch channels a model of this configuration takes (patches.patch_channels)."""
    return patch_channels(cfg.native)


def log_intensity(x):
    """The patches' intensity channels (even ones) as log(1 + I); the masks (odd ones) as they are."""
    import torch
    parts = [torch.log1p(x[:, c:c + 1].clamp_min(0)) if c % 2 == 0 else x[:, c:c + 1] for c in range(x.shape[1])]
    return torch.cat(parts, 1)


def _hash(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


@dataclass
class SegmentCNN:
    config: CNNConfig
    classes: list[str] = field(default_factory=list)
    temperature: float = 1.0
    feat_mean: np.ndarray | None = None
    feat_std: np.ndarray | None = None
    history: dict = field(default_factory=dict)
    data_hash: str = ""
    nets: list = field(default_factory=list)     # the ensemble's members (config.members)
    needs_image = True              # naming a segment needs its frame (the SVM needs only its features)

    # --- inputs -------------------------------------------------------------------------------
    def _raw_scalars(self, scale: np.ndarray, X: np.ndarray | None) -> np.ndarray:
        parts = [] if self.config.inputs == "features" else [np.asarray(scale, np.float64)]
        if self.config.inputs != "patch":
            parts.append(_transform(np.atleast_2d(X), self.config.features, True))
        return np.concatenate(parts, 1) if parts else np.zeros((len(scale), 0))

    def _scalars(self, scale: np.ndarray, X: np.ndarray | None) -> np.ndarray:
        """Box scale and (log-transformed) features, standardised by the training set's mean and spread."""
        return ((self._raw_scalars(scale, X) - self.feat_mean) / self.feat_std).astype(np.float32)

    def _check_channels(self, patches: np.ndarray) -> None:
        if self.config.inputs != "features" and np.ndim(patches) == 4 and np.shape(patches)[1] != in_channels(self.config):
            raise InputError(f"segment CNN: patches of {np.shape(patches)[1]} channels, the model takes {in_channels(self.config)} "
                             f"(cut them with native={self.config.native})")

    # --- training -----------------------------------------------------------------------------
    @classmethod
    def train(cls, patches: np.ndarray, scale: np.ndarray, X: np.ndarray, y, config: CNNConfig,
              frames: np.ndarray | None = None, progress: Callable[[int, int], bool | None] | None = None) -> "SegmentCNN":
        """patches (N, 2, CONTEXT, CONTEXT) and scale (N, 2) from patches.cut_patches; X (N, F) the
        features in config.features order; frames: each segment's frame (the held-back split)."""
        y = np.asarray(y).astype(str)
        classes = sorted(set(y.tolist()))
        if len(classes) < 2:
            raise InputError("segment CNN: need labelled segments of at least 2 classes")
        m = cls(config, classes)
        m._check_channels(patches)
        raw = m._raw_scalars(scale, X)
        m.feat_mean, m.feat_std = raw.mean(0), raw.std(0) + 1e-6
        yi = np.searchsorted(classes, y)
        tr, va = _split(yi, frames, config.val_fraction, config.seed)
        S = m._scalars(scale, X)
        use_patch = config.inputs != "features"
        if not use_patch:                    # the head alone: no image goes in
            patches = np.zeros((len(yi), 2, 1, 1), np.float32)
        Pv, Sv, yv = (centre(patches[va]) if use_patch else patches[va]), S[va], yi[va]
        refit = config.refit and len(va) >= 5
        members = max(config.members, 1)
        total = members * config.epochs * (2 if refit else 1)

        def train_members(idx, val, first):
            nets, hists = [], []
            for k in range(members):
                def step(ep, _k=k):
                    return progress(first + _k * config.epochs + ep, total) if progress is not None else None
                net, hist = _train_member(config, config.seed + k, patches, S, yi, idx, val, len(classes), step,
                                          keep_best=not refit)
                nets.append(net)
                hists.append(hist)
            return nets, hists
        m.nets, hists = train_members(tr, (Pv, Sv, yv), 0)
        if len(va) >= 5:
            m.temperature = _temperature(m._logits(Pv, Sv), yv)
        m.history = {"train": int(len(tr)), "held_back": int(len(va)), "members": len(m.nets), "epochs": hists[0],
                     "best_epoch": [int(min(h, key=lambda e: e["val_loss"])["epoch"]) if h else config.epochs for h in hists]}
        if refit:          # the same recipe on every segment; the temperature stays the one measured
            m.nets, _ = train_members(np.arange(len(yi)), (Pv[:0], Sv[:0], yv[:0]), members * config.epochs)
            m.history.update({"refit_on": int(len(yi)), "best_epoch": [config.epochs] * members})
            m.__dict__.pop("_fast_key", None)
        m.data_hash = _hash(patches, scale, np.asarray(X, np.float64), yi)
        return m

    # --- use ----------------------------------------------------------------------------------
    def _logits(self, P: np.ndarray, S: np.ndarray) -> np.ndarray:
        """The members' mean logits (one member: its logits), from folded inference copies: each member
        in OpenCV's DNN engine where that gives torch's outputs (opencv_infer.py), else the members as
        one frozen TorchScript network (ensemble_merge.py). On one core, three members of three
        segments: 1.6-2.6 ms one after another in OpenCV, 2.3-3.3 ms merged in TorchScript, 3.0-4.8 ms
        merged in OpenCV (its grouped convolutions are slow); one member 0.6-1.0 against 1.4-2.3 ms."""
        from .opencv_infer import opencv_copy
        from .torch_infer import inference_copy
        key = tuple(id(n) for n in self.nets)
        if self.__dict__.get("_fast_key") != key:
            rng = np.random.default_rng(0)
            example = (rng.random((2,) + tuple(np.shape(P)[1:]), dtype=np.float32),
                       rng.standard_normal((2, np.shape(S)[1])).astype(np.float32))
            fast = [opencv_copy(inference_copy(n, channels_last=False), example, {0: "segments"}) for n in self.nets]
            if any(f is None for f in fast):
                from .ensemble_merge import merged_ensemble
                net = merged_ensemble(self.nets) if len(self.nets) > 1 else self.nets[0]
                fast = [inference_copy(net, _example(P, S))]
            self.__dict__["_fast"] = fast
            self.__dict__["_fast_key"] = key
        fast = self.__dict__["_fast"]
        if isinstance(fast[0], OpenCVNet):
            return fast[0](P, S) if len(fast) == 1 else np.mean([f(P, S) for f in fast], axis=0)
        return _logits(fast, P, S)

    def predict_proba(self, patches: np.ndarray, scale: np.ndarray, X: np.ndarray | None) -> np.ndarray:
        if len(scale) == 0:
            return np.zeros((0, len(self.classes)))
        self._check_channels(patches)
        P = centre(patches) if self.config.inputs != "features" else np.zeros((len(scale), 2, 1, 1), np.float32)
        z = self._logits(P, self._scalars(scale, X)) / self.temperature
        z = z - z.max(1, keepdims=True)
        e = np.exp(z)
        return e / e.sum(1, keepdims=True)

    def predict(self, patches, scale, X) -> np.ndarray:
        return np.asarray(self.classes)[self.predict_proba(patches, scale, X).argmax(1)] if len(scale) else np.array([], str)

    def predict_with_confidence(self, patches, scale, X) -> tuple[np.ndarray, np.ndarray]:
        P = self.predict_proba(patches, scale, X)
        k = P.argmax(1)
        return np.asarray(self.classes)[k], P[np.arange(len(k)), k]

    # --- storage: safetensors, never pickle ----------------------------------------------------
    def to_bytes(self) -> bytes:
        from safetensors.torch import save
        meta = {"format": FORMAT, "config": json.dumps(asdict(self.config)), "classes": json.dumps(self.classes),
                "temperature": repr(self.temperature), "feat_mean": json.dumps(self.feat_mean.tolist()),
                "feat_std": json.dumps(self.feat_std.tolist()), "history": json.dumps(self.history),
                "data_hash": self.data_hash}
        meta["members"] = str(len(self.nets))
        return save({f"{i}.{k}": v.contiguous() for i, net in enumerate(self.nets) for k, v in net.state_dict().items()},
                    metadata=meta)

    @classmethod
    def from_bytes(cls, blob: bytes, where: str = "model") -> "SegmentCNN":
        from safetensors.torch import load
        meta = checked_metadata(blob, where, "segment CNN", FORMAT)
        cfg = json.loads(meta["config"])
        cfg.setdefault("native", 0)          # files from before the native view had none
        cfg = CNNConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in cfg.items()})
        m = cls(cfg, json.loads(meta["classes"]), float(meta["temperature"]), np.asarray(json.loads(meta["feat_mean"])),
                np.asarray(json.loads(meta["feat_std"])), json.loads(meta["history"]), meta["data_hash"])
        state = load(blob)
        n_s = (0 if cfg.inputs == "features" else 2) + (0 if cfg.inputs == "patch" else len(cfg.features))
        m.nets = []
        for i in range(int(meta.get("members", "1"))):
            net = _net(cfg, n_s, len(m.classes))
            own = {k.split(".", 1)[1]: v for k, v in state.items() if k.split(".", 1)[0] == str(i)}
            try:
                net.load_state_dict(own)
            except RuntimeError as e:
                raise InputError(f"{where}: segment CNN weights do not fit its configuration ({str(e).splitlines()[0]})") from None
            m.nets.append(net.eval())
        return m

    def save(self, path) -> None:
        with open(path, "wb") as f:
            f.write(self.to_bytes())

    @classmethod
    def load(cls, path) -> "SegmentCNN":
        with open(path, "rb") as f:
            return cls.from_bytes(f.read(), str(path))


def _example(P: np.ndarray, S: np.ndarray) -> tuple:
    """Two zero rows shaped like the inputs, to trace a member on (any batch size runs afterwards)."""
    import torch
    x = torch.zeros((2,) + tuple(np.shape(P)[1:])).contiguous(memory_format=torch.channels_last)
    return x, torch.zeros((2, np.shape(S)[1]))


def _logits(nets: list, P: np.ndarray, S: np.ndarray) -> np.ndarray:
    import torch
    with torch.inference_mode():
        x = torch.from_numpy(np.ascontiguousarray(P, np.float32)).contiguous(memory_format=torch.channels_last)
        s = torch.from_numpy(S)
        return np.mean([net.eval()(x, s).numpy() for net in nets], axis=0)


def _train_member(config: CNNConfig, seed: int, patches, S, yi, tr, val, n_classes: int, step, keep_best: bool = True):
    """One network: AdamW, cosine schedule, class-balanced loss; the epoch with the lowest held-back loss
    (keep_best), else the last."""
    import torch
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    use_patch = config.inputs != "features"
    net = _net(config, S.shape[1], n_classes)
    opt = torch.optim.AdamW(net.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    per_epoch = max(-(-len(tr) // config.batch), 4)      # small sets: a few passes an epoch all the same
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, config.epochs * per_epoch)
    counts = np.bincount(yi[tr], minlength=n_classes).astype(np.float32)
    weight = torch.tensor(np.where(counts > 0, counts.sum() / np.maximum(counts, 1) / n_classes, 0.0), dtype=torch.float32)
    loss_fn = torch.nn.CrossEntropyLoss(weight=weight)
    Pv, Sv, yv = val
    best, best_state, hist = np.inf, None, []
    for ep in range(config.epochs):
        net.train()
        order = np.concatenate([rng.permutation(tr) for _ in range(-(-per_epoch * config.batch // len(tr)))])
        for k in range(per_epoch):
            b = order[k * config.batch:(k + 1) * config.batch]
            if len(b) < 2:
                continue
            xb = patches[b] if not use_patch else augment(patches[b], rng, gain_sigma=config.gain_sigma, looks=config.speckle_looks,
                                                            mirror=config.mirror) if config.augment else centre(patches[b])
            out = net(torch.from_numpy(np.ascontiguousarray(xb)), torch.from_numpy(S[b]))
            loss = loss_fn(out, torch.from_numpy(yi[b]).long())
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
        if len(yv):
            logits = _logits([net], Pv, Sv)
            vl = float(torch.nn.functional.cross_entropy(torch.from_numpy(logits), torch.from_numpy(yv).long()))
            hist.append({"epoch": ep + 1, "val_loss": round(vl, 4), "val_acc": round(float(np.mean(logits.argmax(1) == yv)), 4)})
            if keep_best and vl < best:
                best, best_state = vl, {k: v.detach().clone() for k, v in net.state_dict().items()}
        if step(ep + 1) is False:
            from .errors import TrainingCancelled
            raise TrainingCancelled("training cancelled")
    if best_state is not None:
        net.load_state_dict(best_state)
    return net.eval(), hist


def _split(yi: np.ndarray, frames, fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Training and held-back indices: the latest frames (by index) when frames are known, else a
    stratified random fraction. No held-back set below 20 segments."""
    n = len(yi)
    idx = np.arange(n)
    if n < 20 or fraction <= 0:
        return idx, idx[:0]
    if frames is not None:
        f = np.asarray(frames)
        cut = np.quantile(f, 1 - fraction)
        va = idx[f > cut] if np.any(f > cut) else idx[f >= cut]
        if 0 < len(va) < n:
            return idx[~np.isin(idx, va)], va
    from sklearn.model_selection import train_test_split
    try:
        tr, va = train_test_split(idx, test_size=fraction, random_state=seed, stratify=yi)
    except ValueError:
        tr, va = train_test_split(idx, test_size=fraction, random_state=seed)
    return np.sort(tr), np.sort(va)


def _temperature(logits: np.ndarray, y: np.ndarray) -> float:
    """The scalar T minimising the NLL of softmax(logits / T) on held-back segments."""
    from scipy.optimize import minimize_scalar

    def nll(logt):
        z = logits / np.exp(logt)
        z = z - z.max(1, keepdims=True)
        return float(np.mean(np.log(np.exp(z).sum(1)) - z[np.arange(len(y)), y]))
    r = minimize_scalar(nll, bounds=(-3, 3), method="bounded")
    return float(np.exp(r.x))
