"""What the learned segment classifier sees of a segment: its polar patch with some context around it,
resized to a fixed grid, and its mask, plus the scale the resize throws away (log bins and beams of the
box), and optionally (`native`) the same two channels of a window of fixed size in frame pixels, where a
chain's links and a propeller's blades keep their true size and what lies around the box is seen; on the
real watertank frames it lifts held-out naming by 3-4 points (cnn.py). Intensities are divided by the
frame's floor level (the median of its non-zero pixels), so gain changes between dives are a shift the
network learns to ignore, not a new image.

Patches are cut CONTEXT x CONTEXT; training crops PATCH x PATCH at random inside them (small range and
bearing shifts), use crops the centre. Augmentation follows how sonar varies: shifts, and optionally
gain, speckle (a multiplicative Gamma field, as fully developed speckle is) and a mirror in bearing (an
object mirrored across the beam axis is still an object with its shadow behind it along range); never a
flip in range, which would put the shadow in front. (The CNN's defaults keep shifts only: measured.)
"""

from __future__ import annotations

from typing import Iterable

import cv2
import numpy as np

PATCH = 32
CONTEXT = 40


def floor_level(image: np.ndarray) -> float:
    """The frame's typical background level: what intensities are measured against."""
    flat = np.asarray(image).ravel()
    lit = np.flatnonzero(flat != 0)             # the nonzero pixels in order (of a bool array: 5x faster)
    if lit.size == 0:
        return 1.0
    return float(max(np.median(flat[lit[:: max(1, lit.size // 4096)]]), 1e-3))


def patch_channels(native: int) -> int:
    """(intensity, mask) of the box view, and of the native-scale view when native > 0."""
    return 4 if native else 2


def cut_patches(image: np.ndarray, segments: Iterable[tuple[tuple[int, int, int, int], np.ndarray]],
                size: int = CONTEXT, margin: float = 0.3, native: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(N, C, size, size) float32 patches and (N, 2) log box sizes, from an (enhanced) polar image and
    each segment's (bbox, mask patch). Channels: intensity / floor level and mask of the box grown by
    `margin`; with native > 0, two more: the same of a window of `native` frame pixels (its centred
    PATCH crop) around the box's centre, at one scale for every segment."""
    segments = list(segments)
    out = np.zeros((len(segments), patch_channels(native), size, size), np.float32)
    scale = np.zeros((len(segments), 2), np.float32)
    if not segments:
        return out, scale
    img = np.asarray(image, np.float32) / floor_level(image)
    for k, ((b0, b1, m0, m1), mask) in enumerate(segments):
        h, w = b1 - b0, m1 - m0
        # the crop: the box grown by `margin` each side (at least 3 px), scaled by size/PATCH so the
        # centred PATCH crop holds the box and its margin
        gb = (h * (1 + 2 * margin) + 6) * size / PATCH
        gm = (w * (1 + 2 * margin) + 6) * size / PATCH
        out[k, 0:2] = _window(img, (b0, b1, m0, m1), mask, gb, gm, size)
        if native:
            side = native * size / PATCH
            out[k, 2:4] = _window(img, (b0, b1, m0, m1), mask, side, side, size)
        scale[k] = np.log1p([h, w])
    return out, scale


def _window(img: np.ndarray, box, mask: np.ndarray, gb: float, gm: float, size: int) -> np.ndarray:
    """(2, size, size): the image and the segment's mask in a gb x gm window centred on the box, resized."""
    H, W = img.shape
    b0, b1, m0, m1 = box
    cb, cm = (b0 + b1) / 2, (m0 + m1) / 2
    r0, r1 = int(np.floor(cb - gb / 2)), int(np.ceil(cb + gb / 2))
    c0, c1 = int(np.floor(cm - gm / 2)), int(np.ceil(cm + gm / 2))
    both = np.zeros((r1 - r0, c1 - c0, 2), np.float32)   # image and mask as two channels: one resize
    rs, re, cs, ce = max(r0, 0), min(r1, H), max(c0, 0), min(c1, W)
    if re > rs and ce > cs:
        both[rs - r0:re - r0, cs - c0:ce - c0, 0] = img[rs:re, cs:ce]
    # the mask where it falls inside the window (a native window can be smaller than a long segment)
    mb0, mb1 = max(b0, r0), min(b1, r1)
    mm0, mm1 = max(m0, c0), min(m1, c1)
    if mb1 > mb0 and mm1 > mm0:
        both[mb0 - r0:mb1 - r0, mm0 - c0:mm1 - c0, 1] = mask[mb0 - b0:mb1 - b0, mm0 - m0:mm1 - m0]
    interp = cv2.INTER_AREA if both.shape[0] >= size and both.shape[1] >= size else cv2.INTER_LINEAR
    return cv2.resize(both, (size, size), interpolation=interp).transpose(2, 0, 1)


def centre(patches: np.ndarray, size: int = PATCH) -> np.ndarray:
    o = (patches.shape[-1] - size) // 2
    return patches[..., o:o + size, o:o + size]


def augment(patches: np.ndarray, rng: np.random.Generator, size: int = PATCH, gain_sigma: float = 0.25,
            looks: float = 6.0, mirror: bool = True) -> np.ndarray:
    """A randomly varied PATCH crop of each CONTEXT patch: gain, speckle, shift, bearing mirror."""
    n, c, S, _ = patches.shape
    out = np.empty((n, c, size, size), np.float32)
    off = rng.integers(0, S - size + 1, size=(n, 2))
    for k in range(n):
        out[k] = patches[k, :, off[k, 0]:off[k, 0] + size, off[k, 1]:off[k, 1] + size]
    gain = np.exp(rng.normal(0.0, gain_sigma, size=(n, 1, 1))).astype(np.float32)
    out[:, 0::2] *= gain[:, None]          # the intensity channels (even); masks (odd) stay as they are
    if looks > 0:
        out[:, 0::2] *= rng.gamma(looks, 1.0 / looks, size=(n, (c + 1) // 2, size, size)).astype(np.float32)
    if mirror:
        flip = rng.random(n) < 0.5
        out[flip] = out[flip][..., ::-1]
    return out
