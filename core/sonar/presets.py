"""Sonar presets: the sonars our users fly, at their native sizes (degrees only here, at the edge)."""

from __future__ import annotations

from ..errors import NotFound

import math
from dataclasses import replace

from .frame import Mounting, SonarSpec

d = math.radians

PRESETS: dict[str, SonarSpec] = {
    # Tritech Gemini 720i: 120 deg x 20 deg, 720 kHz, 20 Hz, up to 120 m (the active-labelling paper's sonar)
    "gemini-720i": SonarSpec("Gemini 720i", d(120), d(20), 720e3, 1500.0, 20.0, 20.0, 512, 1500, 0.5),
    # Teledyne BlueView P900-130: 130 deg, 768 beams, 2.54 cm bins (the segmentation paper's sonar)
    "p900-130": SonarSpec("BlueView P900-130", d(130), d(20), 900e3, 1500.0, 40.0, 10.0, 768, 1500, 1.0),
    # SoundMetrics ARIS Explorer 3000: 30 deg, 128 beams, 14 deg vertical, high resolution
    "aris-3000": SonarSpec("ARIS Explorer 3000", d(30), d(14), 3.0e6, 1500.0, 10.0, 15.0, 128, 1000, 0.7),
    # BlueView MB2250-like downward profiling multibeam: 80 deg across track, 1 deg along track
    "mb2250": SonarSpec("BlueView MB2250", d(80), d(1), 2.25e6, 1500.0, 12.0, 20.0, 256, 600, 1.0, kind="profiler"),
}

# Mountings: imaging sonars tilted down, the profiler looking straight down (boresight = vehicle +z).
MOUNTINGS: dict[str, Mounting] = {
    "fls-tilt-20": Mounting((0.5, 0.0, 0.2), (0.0, d(-20), 0.0)),
    "fls-tilt-25": Mounting((0.5, 0.0, 0.2), (0.0, d(-25), 0.0)),
    "fls-tilt-10": Mounting((0.5, 0.0, 0.2), (0.0, d(-10), 0.0)),
    # pitch -90 deg turns the boresight (x) down; the fan (y) stays across track
    "profiler-down": Mounting((0.0, 0.0, 0.3), (0.0, d(-90), 0.0)),
}


def preset(name: str, n_beams: int | None = None, n_bins: int | None = None, max_range: float | None = None) -> SonarSpec:
    """A preset, optionally resized (tests run on small frames)."""
    try:
        s = PRESETS[name]
    except KeyError:
        raise NotFound(f"unknown sonar preset {name!r}; known: {', '.join(PRESETS)}") from None
    kw = {}
    if n_beams:
        kw["n_beams"] = int(n_beams)
    if n_bins:
        kw["n_bins"] = int(n_bins)
    if max_range:
        kw["max_range"] = float(max_range)
    return replace(s, **kw) if kw else s
