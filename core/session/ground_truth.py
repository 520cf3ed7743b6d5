"""Read access to the simulator's ground truth, kept apart from operator labels."""

from __future__ import annotations

import json

import lz4.frame
import numpy as np

from .session import Session


class GroundTruth:
    def __init__(self, session: Session):
        self.session = session
        self.store = session.store

    def __bool__(self) -> bool:
        return self.store.count("gt_frames") > 0

    def informative(self) -> np.ndarray:
        """Per frame: 1 informative, 0 not, -1 unknown."""
        out = np.full(len(self.session), -1, np.int8)
        for f, v in self.store.reader().execute("SELECT frame_idx, informative FROM gt_frames"):
            if v is not None and 0 <= f < out.size:
                out[f] = v
        return out

    def masked_frames(self) -> list[int]:
        """Frames that carry a per-pixel object mask, without decompressing one."""
        rows = self.store.reader().execute("SELECT frame_idx FROM gt_frames WHERE mask IS NOT NULL ORDER BY frame_idx")
        return [int(r[0]) for r in rows]

    def frame(self, idx: int, with_mask: bool = True) -> dict | None:
        """Truth of one frame; with_mask=False skips decompressing the mask (overlays during playback)."""
        cols = "pose, informative, features, objects, " + ("mask" if with_mask else "NULL")
        row = self.store.reader().execute(f"SELECT {cols} FROM gt_frames WHERE frame_idx=?", (idx,)).fetchone()
        if row is None:
            return None
        pose, inf, feats, objs, mask = row
        m = None
        if mask is not None:
            f = self.session.frames[idx]
            m = np.frombuffer(lz4.frame.decompress(mask), np.int16).reshape(f.n_bins, f.n_beams)
        return {"pose": json.loads(pose), "informative": None if inf is None else bool(inf),
                "features": json.loads(feats), "objects": json.loads(objs), "mask": m}

    def scene(self, key: str):
        row = self.store.reader().execute("SELECT value FROM gt_scene WHERE key=?", (key,)).fetchone()
        return None if row is None else row[0]

    def objects(self) -> list[dict]:
        b = self.scene("objects")
        return json.loads(b) if b else []

    def scenario(self) -> dict | None:
        return self.store.get_json("scenario")
