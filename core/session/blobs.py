"""Arrays kept in the session as compressed npz blobs (no pickles: a file from elsewhere cannot run code)."""

from __future__ import annotations

import io

import numpy as np


def npz_bytes(**arrays: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def load_npz(blob: bytes) -> dict[str, np.ndarray]:
    with np.load(io.BytesIO(blob), allow_pickle=False) as z:
        return {k: z[k] for k in z.files}
