"""Frames referenced in place as fan-image files: re-read the image and resample it with the fan
geometry stored in the reference."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from . import register_source_kind

KIND = "fan-image-file"


def reference(path: Path, fan, n_beams: int, n_bins: int) -> str:
    return json.dumps({"file": str(Path(path).resolve()), "fan": fan.to_dict(), "n_beams": n_beams, "n_bins": n_bins})


def resolve(uri: str, ref: str, meta: dict) -> np.ndarray:
    from ..io.fan_images import FanResampler, FanSpec, read_image
    d = json.loads(ref)
    rs = FanResampler(FanSpec.from_dict(d["fan"]), d["n_beams"], d["n_bins"])
    return rs(read_image(Path(d["file"])))


register_source_kind(KIND, resolve)
