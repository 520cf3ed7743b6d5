"""The outline of a segment: the outer contour of its pixels once the gaps it was grown across are closed.

A segment grown with the distance criterion (D_seg) may be several 8-connected pieces: bright pixels
joined across dim gaps narrower than D_seg. Its shape (area, hull, perimeter; the contour drawn on
the view) is that of the pieces with those gaps closed, so the outline is taken after a morphological
closing with the same kernel that bridged them during growth. Without the closing, a segment of
speckle that percolated over the seabed is thousands of one-pixel contours, and its "shape" would be
that of whichever piece is largest.
"""

from __future__ import annotations

import cv2
import numpy as np


def bridge_kernel(radius: int) -> np.ndarray | None:
    """The structuring element of growth (radius = D_seg // 2); None for no bridging."""
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1)) if radius > 0 else None


def outline_pieces(mask: np.ndarray, bridge_radius: int = 0, most: int = 32) -> list[np.ndarray]:
    """The outer contours of the segment's pieces once its gaps are closed by the bridge, longest first
    (at most `most`), each a (K, 2) int array of (row, col) in `mask` coordinates. One for a learned
    segment (a connected region); a grown one keeps scraps the closing does not reach (on the real tank
    frames a median of 3 pieces), and an operator's join or a stroke off its edge adds more. The view
    draws them all: they are pixels a label takes with it."""
    pad = bridge_radius + 1
    m = cv2.copyMakeBorder(mask.astype(np.uint8, copy=False), pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=0)
    kernel = bridge_kernel(bridge_radius)
    if kernel is not None:
        m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, kernel)
    contours, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    out = []
    for c in sorted(contours, key=len, reverse=True)[:most]:
        c = c[:, 0, :]
        rows = np.clip(c[:, 1] - pad, 0, mask.shape[0] - 1)
        cols = np.clip(c[:, 0] - pad, 0, mask.shape[1] - 1)
        out.append(np.stack([rows, cols], 1).astype(np.int64))
    return out


def outline(mask: np.ndarray, bridge_radius: int = 0) -> np.ndarray:
    """(K, 2) int array of (row, col) in `mask` coordinates: the largest outer contour, closed by the
    bridge: the segment's main body, whose shape the features describe."""
    pieces = outline_pieces(mask, bridge_radius, most=1)
    return pieces[0] if pieces else np.zeros((0, 2), np.int64)
