"""A learned segmenter beside the paper's peak rule: a compact encoder-decoder (U-Net, Ronneberger et al.
2015, two poolings) on the whole polar frame, trained from per-pixel object masks, whose connected
components are segments the rest of the pipeline takes unchanged (description, naming, labels, maps).

Why: on the real ARIS watertank frames the peak rule cannot hold 70 % segment precision at any recall the
search found (best 57 %), because dim objects need a low h_peak and a low h_peak seeds the floor's speckle.
A network sees an object's shape and its shadow, not only a peak above a running mean.

Input: the insonification-corrected frame divided by its floor level (the median of the fan), averaged
over `range_step` bins, log1p; so gain and source level cancel and one network serves frames of any
brightness, and the probabilities are spread back to every bin. Training: random crops
of `crop_bins` bins over all beams from the training frames, log-normal gain between crops, BCE + soft
Dice (objects are ~6 % of the pixels). The last `val_fraction` of the training frames (by frame index,
never a frame on both sides) picks the epoch and the probability threshold and minimum size: the
point deepest inside the recall and precision targets (the largest of its smaller margin to them).
`size_rule="largest-size"` takes instead the largest minimum size among the points at least half as
deep; on the watertank frames it named no better (see choose_threshold), so it is not the default.
Stored as safetensors with a JSON header (no pickle; nothing in the file can run).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from typing import Callable, Sequence

import cv2
import numpy as np

from ..errors import InputError
from ..io.safetensors_meta import checked_metadata
from .segmenter import Segment

FORMAT = "sonardesk-learned-segmenter/1"
KIND = "learned-segmenter"


@dataclass(frozen=True)
class SegmenterConfig:
    width: int = 8                  # channels at full resolution (then 2x, 4x)
    epochs: int = 80
    steps_per_epoch: int = 20
    batch: int = 16
    crop_bins: int = 128            # training crops: this many bins, every beam
    lr: float = 3e-3
    weight_decay: float = 1e-4
    pos_weight: float = 1.0         # BCE weight of object pixels
    gain_sigma: float = 0.15        # log-normal gain between crops
    val_fraction: float = 0.15
    target_recall: float = 0.9      # the threshold search: the point deepest inside both targets
    target_precision: float = 0.7   # (the largest worst margin to them) on the validation frames
    eval_every: int = 5             # epochs between validations (the kept network is the best validated)
    range_step: int = 3             # the network sees range averaged over this many bins: the objects are
    #                                 tens of bins long. On the watertank frames, 4 runs each, range step 3
    #                                 named the segments better than 2 in every pair of seeds (CNN, mean per
    #                                 class 86.0-91.0 % against 83.8-88.0 %), recall 90.7-96.9 % against
    #                                 95.3-96.6 %, precision 71.6-76.9 % against 69.8-80.2 %, and a frame
    #                                 costs a third fewer rows (bench_learned_segmenter.py --range-step)
    seed: int = 0
    size_rule: str = "margin"       # the threshold search: "margin" (deepest point) or "largest-size"


def floor_ratio(image: np.ndarray, range_step: int = 1) -> np.ndarray:
    """The network's input: log1p of the frame over its floor level (the median of the lit fan, from
    every third bin and beam), averaged over range_step bins (before the log: the blocks' mean intensity)."""
    I = np.asarray(image, np.float32)
    sub = I[::3, ::3]
    lit = sub[sub > 0]
    floor = float(np.median(lit)) if lit.size else 1.0
    a = np.maximum(I, 0)
    a *= 1.0 / max(floor, 1e-6)
    a = np.ascontiguousarray(range_mean(a, range_step), dtype=np.float32)
    return np.log1p(a, out=a)


def range_mean(a: np.ndarray, step: int) -> np.ndarray:
    """Mean over blocks of `step` bins along range (axis -2); a last, partial block is filled out with
    copies of the last bin."""
    if step <= 1:
        return a
    if not np.issubdtype(a.dtype, np.floating):
        a = a.astype(np.float64)
    h = a.shape[-2]
    r = h % step
    q = h - r
    out = a[..., 0:q:step, :] + a[..., 1:q:step, :]       # the blocks summed in order, then divided: the same
    for j in range(2, step):                              # float32 values as .mean over a reshape, 4x faster
        out += a[..., j:q:step, :]
    out /= step
    if r:
        tail = (a[..., q:, :].sum(-2) + (step - r) * a[..., -1, :]) / step
        out = np.concatenate([out, tail[..., None, :]], -2)
    return out


def _net(width: int):
    import torch
    from torch import nn
    from torch.nn import functional as F

    def block(a, b):
        return nn.Sequential(nn.Conv2d(a, b, 3, padding=1), nn.BatchNorm2d(b), nn.ReLU(),
                             nn.Conv2d(b, b, 3, padding=1), nn.BatchNorm2d(b), nn.ReLU())

    class PolarUNet(nn.Module):
        """Encoder 1 -> w -> 2w -> 4w with 2x2 pooling, decoder with skip connections, one logit per pixel."""

        def __init__(self):
            super().__init__()
            w = width
            self.e1, self.e2, self.e3 = block(1, w), block(w, 2 * w), block(2 * w, 4 * w)
            self.u2, self.d2 = nn.ConvTranspose2d(4 * w, 2 * w, 2, 2), block(4 * w, 2 * w)
            self.u1, self.d1 = nn.ConvTranspose2d(2 * w, w, 2, 2), block(2 * w, w)
            self.out = nn.Conv2d(w, 1, 1)

        def forward(self, x):
            a = self.e1(x)
            b = self.e2(F.max_pool2d(a, 2))
            c = self.e3(F.max_pool2d(b, 2))
            b = self.d2(torch.cat([self.u2(c), b], 1))
            a = self.d1(torch.cat([self.u1(b), a], 1))
            return self.out(a)

    return PolarUNet()


def _pad4(x: np.ndarray) -> np.ndarray:
    """Pad bins and beams up to multiples of 4 (two poolings)."""
    h, w = x.shape[-2:]
    return np.pad(x, [(0, 0)] * (x.ndim - 2) + [(0, -h % 4), (0, -w % 4)])


def components(prob: np.ndarray, threshold: float, min_px: int) -> list[Segment]:
    """The 8-connected regions above threshold, at least min_px each, as segments (peak: most probable
    pixel), in label order. The labels alone are taken from OpenCV (its statistics cost 5 times the
    labelling on a watertank frame); each region's pixels come from one stable sort of the lit pixels by
    label, so they are in raster order, as np.nonzero gives them."""
    above = prob > threshold
    n, lab = cv2.connectedComponents(above.view(np.uint8), connectivity=8, ltype=cv2.CV_32S)
    if n <= 1:
        return []
    flat = lab.ravel()
    lit = np.flatnonzero(above)                # the labelled pixels (nonzero of a bool array: 7x faster)
    which = flat[lit]
    pix = lit[np.argsort(which, kind="stable")]
    ends = np.cumsum(np.bincount(which, minlength=n)[1:])
    pflat, width = prob.ravel(), lab.shape[1]
    out, start = [], 0
    for end in ends.tolist():
        if end - start >= min_px:
            p = pix[start:end]
            b, m = (p // width).astype(np.int32), (p % width).astype(np.int32)
            j = int(np.argmax(pflat[p]))
            out.append(Segment(b, m, (int(b[j]), int(m[j])), float(threshold)))
        start = end
    return out


class LearnedSegmenter:
    """Callable like PeakSegmenter: polar frame (bins x beams, insonification-corrected) -> segments."""

    def __init__(self, config: SegmenterConfig, net, threshold: float = 0.5, min_px: int = 20,
                 history: list | None = None, trained_on: dict | None = None):
        """The network runs in OpenCV's DNN engine where that gives torch's outputs (opencv_infer.py: a
        third faster on one core), else in frozen TorchScript; `engine` says which."""
        import torch
        from .opencv_infer import opencv_copy
        from .torch_infer import inference_copy
        self.config, self.net = config, net.eval()
        example = np.random.default_rng(0).random((1, 1, 64, 32), dtype=np.float32)
        self._cv = opencv_copy(inference_copy(self.net, channels_last=False), (example,), {2: "bins", 3: "beams"})
        self._fast = None if self._cv is not None else inference_copy(
            self.net, (torch.from_numpy(example).contiguous(memory_format=torch.channels_last),))
        self.engine = "opencv" if self._cv is not None else "torch"
        self.threshold, self.min_px = float(threshold), int(min_px)
        self.history, self.trained_on = history or [], trained_on or {}

    def probability(self, image: np.ndarray) -> np.ndarray:
        """Object probability per pixel of the full frame (the network's range blocks spread back linearly)."""
        import torch
        step = self.config.range_step
        x = floor_ratio(image, step)
        if self._cv is not None:
            from scipy.special import expit
            p = expit(self._cv(_pad4(x)[None, None])[0, 0, : x.shape[0], : x.shape[1]])
        else:
            t = torch.from_numpy(_pad4(x)[None, None]).contiguous(memory_format=torch.channels_last)
            with torch.inference_mode():
                p = torch.sigmoid(self._fast(t))[0, 0].numpy()[: x.shape[0], : x.shape[1]]
        h, w = np.shape(image)[-2:]
        if step > 1:   # block centres -> bins: linear in range, the edge blocks held
            p = cv2.resize(np.ascontiguousarray(p), (w, p.shape[0] * step), interpolation=cv2.INTER_LINEAR)
        return np.ascontiguousarray(p[:h])

    def __call__(self, image: np.ndarray) -> list[Segment]:
        return components(self.probability(image), self.threshold, self.min_px)

    # --- training ------------------------------------------------------------------------------
    @classmethod
    def train(cls, images: Sequence[np.ndarray], masks: Sequence[np.ndarray], frames: Sequence[int] | None = None,
              config: SegmenterConfig | None = None, progress: Callable[[int, int], bool | None] | None = None
              ) -> "LearnedSegmenter":
        """Train on frames (images with object masks, mask > 0 is an object). The last val_fraction of the
        frames, by index, picks the epoch, the threshold and the minimum size."""
        import torch
        from torch.nn import functional as F

        cfg = config or SegmenterConfig()
        n = len(images)
        if n != len(masks) or n < 2:
            raise InputError(f"learned segmenter: needs at least 2 frames with masks (got {n} frames, {len(masks)} masks)")
        frames = np.arange(n) if frames is None else np.asarray(frames)
        order = np.argsort(frames, kind="stable")
        n_val = max(1, int(round(n * cfg.val_fraction))) if n >= 5 and cfg.val_fraction > 0 else 0
        tr, va = order[: n - n_val], order[n - n_val:]
        for i, (im, m) in enumerate(zip(images, masks)):
            if np.shape(im) != np.shape(m):
                raise InputError(f"learned segmenter: frame {int(frames[i])} mask {np.shape(m)} does not match its image {np.shape(im)}")
        X = [floor_ratio(im, cfg.range_step) for im in images]
        Y = [range_mean((np.asarray(m) > 0).astype(np.float32), cfg.range_step) for m in masks]   # soft targets
        torch.manual_seed(cfg.seed)
        rng = np.random.default_rng(cfg.seed)
        net = _net(cfg.width)
        opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
        sched = torch.optim.lr_scheduler.OneCycleLR(opt, cfg.lr, total_steps=cfg.epochs * cfg.steps_per_epoch)
        pw = torch.tensor(cfg.pos_weight)
        best, best_state, hist = -np.inf, None, []
        for ep in range(cfg.epochs):
            net.train()
            for _ in range(cfg.steps_per_epoch):
                xb, yb = _batch(X, Y, tr, cfg, rng)
                logit = net(torch.from_numpy(xb))
                yt = torch.from_numpy(yb)
                p = torch.sigmoid(logit)
                dice = 1 - (2 * (p * yt).sum() + 1) / (p.sum() + yt.sum() + 1)
                loss = F.binary_cross_entropy_with_logits(logit, yt, pos_weight=pw) + dice
                opt.zero_grad()
                loss.backward()
                opt.step()
                sched.step()
            last = ep + 1 == cfg.epochs
            if len(va) and ((ep + 1) % cfg.eval_every == 0 or last):
                model = cls(cfg, net)
                thr, mp, s = choose_threshold([model.probability(images[i]) for i in va], [masks[i] for i in va],
                                              cfg.target_recall, cfg.target_precision, rule=cfg.size_rule)
                hist.append({"epoch": ep + 1, "loss": round(float(loss.detach()), 4), "val_recall": s["recall"],
                             "val_precision": s["precision"], "threshold": thr, "min_px": mp})
                key = margin(s, cfg.target_recall, cfg.target_precision)
                if key > best:
                    best, best_state = key, ({k: v.detach().clone() for k, v in net.state_dict().items()}, thr, mp)
            if progress is not None and progress(ep + 1, cfg.epochs) is False:
                from .errors import TrainingCancelled
                raise TrainingCancelled("training cancelled")
        thr, mp = 0.5, 20
        if best_state is not None:
            net.load_state_dict(best_state[0])
            thr, mp = best_state[1], best_state[2]
        trained_on = {"train_frames": [int(frames[tr].min()), int(frames[tr].max())],
                      "n_train": int(len(tr)), "n_val": int(len(va)),
                      "val_frames": [int(frames[va].min()), int(frames[va].max())] if len(va) else []}
        return cls(cfg, net, thr, mp, hist, trained_on)

    # --- storage: safetensors, never pickle ----------------------------------------------------
    def to_bytes(self) -> bytes:
        from safetensors.torch import save
        meta = {"format": FORMAT, "config": json.dumps(asdict(self.config)), "threshold": repr(self.threshold),
                "min_px": str(self.min_px), "history": json.dumps(self.history), "trained_on": json.dumps(self.trained_on)}
        return save({k: v.contiguous() for k, v in self.net.state_dict().items()}, metadata=meta)

    @classmethod
    def from_bytes(cls, blob: bytes, where: str = "segmenter") -> "LearnedSegmenter":
        from safetensors.torch import load
        meta = checked_metadata(blob, where, "learned segmenter", FORMAT)
        d = json.loads(meta["config"])
        d.setdefault("range_step", 1)        # files from before range_step saw every bin
        d.setdefault("size_rule", "margin")   # and from before the size rule were picked by margin
        cfg = SegmenterConfig(**d)
        net = _net(cfg.width)
        try:
            net.load_state_dict(load(blob))
        except RuntimeError as e:
            raise InputError(f"{where}: segmenter weights do not fit its configuration ({str(e).splitlines()[0]})") from None
        return cls(cfg, net, float(meta["threshold"]), int(meta["min_px"]), json.loads(meta["history"]),
                   json.loads(meta["trained_on"]))

    def save(self, path) -> None:
        with open(path, "wb") as f:
            f.write(self.to_bytes())

    @classmethod
    def load(cls, path) -> "LearnedSegmenter":
        try:
            with open(path, "rb") as f:
                blob = f.read()
        except OSError as e:
            raise InputError(f"{path}: cannot read the segmenter ({e.strerror})") from None
        return cls.from_bytes(blob, str(path))


def _batch(X, Y, frames, cfg: SegmenterConfig, rng) -> tuple[np.ndarray, np.ndarray]:
    """Random crops of crop_bins bins (every beam), a log-normal gain each; padded to a common size."""
    xs, ys = [], []
    for _ in range(cfg.batch):
        i = int(frames[rng.integers(len(frames))])
        h = X[i].shape[0]
        c = min(max(cfg.crop_bins // max(cfg.range_step, 1), 4), h)   # crop_bins counts frame bins
        r0 = int(rng.integers(0, h - c + 1))
        x = X[i][r0:r0 + c]
        if cfg.gain_sigma:
            x = np.log1p(np.expm1(x) * np.exp(rng.normal(0, cfg.gain_sigma)))
        xs.append(x)
        ys.append(Y[i][r0:r0 + c])
    H = max(x.shape[0] for x in xs)
    Wd = max(x.shape[1] for x in xs)
    xb = np.stack([np.pad(x, ((0, H - x.shape[0]), (0, Wd - x.shape[1]))) for x in xs])[:, None]
    yb = np.stack([np.pad(y, ((0, H - y.shape[0]), (0, Wd - y.shape[1]))) for y in ys])[:, None]
    return _pad4(xb).astype(np.float32), _pad4(yb).astype(np.float32)


def margin(scores: dict, target_recall: float, target_precision: float) -> float:
    """How deep inside both targets a result is: the smaller of its two margins (negative: short of one).
    Picking the largest keeps a validation choice robust on frames it did not see, where picking the
    best recall at exactly the target precision lands on the edge and falls off it."""
    return min(scores["recall"] - target_recall, scores["precision"] - target_precision)


def choose_threshold(probs: list[np.ndarray], masks: list[np.ndarray], target_recall: float, target_precision: float,
                     thresholds=(0.5, 0.6, 0.7, 0.8, 0.9, 0.95), min_sizes=(20, 40, 80, 120, 160),
                     rule: str = "margin") -> tuple[float, int, dict]:
    """(threshold, min_px, scores). rule "margin": the largest margin() to the targets. "largest-size":
    when some point meets both targets, the largest minimum size among the points with at least half the
    best margin (then the larger margin). Tried because one segmenter run whose pick was 20 px named 8
    points worse than another's at 120 px; on one network under both rules (bench_learned_segmenter.py
    --compare-size-rules) it picked 40 px against 20, held-out precision fell 3 points and naming did
    not improve (ensemble 87.4 % against 86.2 %, one CNN 84.9 % against 86.9 %)."""
    from .recall import object_scores
    if rule not in ("largest-size", "margin"):
        raise InputError(f"learned segmenter: unknown size rule {rule!r} (largest-size or margin)")
    scored = []
    for t in thresholds:
        for mp in min_sizes:
            s = object_scores([(components(p, t, mp), m) for p, m in zip(probs, masks)])
            scored.append((margin(s, target_recall, target_precision), t, mp, s))
    best = max(scored, key=lambda c: c[0])           # the first of equals: the lowest threshold and size
    if rule == "largest-size" and best[0] >= 0:
        safe = [c for c in scored if c[0] >= 0.5 * best[0]]
        best = max(safe, key=lambda c: (c[2], c[0]))
    return best[1], best[2], best[3]
