"""The acoustics fitted to a real sonar's pictures, per sonar model, which a simulated dive of that sonar
takes over its scenario's own: the speckle's grain and Rician share, the beam crosstalk, the rows common to
all beams at one range, the per-transducer gain spread and the beamformer's spread across beams. They are
the sonar's, not the scene's: the scenario keeps its geometry, TVG, reference range, noise and gain.

All were fitted on the real ARIS 3000 watertank pictures (tank.py says how, realism.py measures the
result), through the chain the dives record with (recording.PICTURE_8BIT), with pings drawn as wedges as
the real pictures draw them: so they are the likeliest values of the sonar's own polar samples. The
Gemini 720i shares them for want of real Gemini frames to fit (an assumption, as its 8-bit chain is).
"""

from __future__ import annotations

from dataclasses import replace

from ..sonar.frame import SonarSpec
from .acoustics import AcousticParams
from .tank import GAIN_SPREAD, ROW_GAIN_DB, TANK_PSF_BEAMS, WEDGE_ACOUSTICS

ARIS_FITTED = {"psf_beams": TANK_PSF_BEAMS, "sensitivity_spread": GAIN_SPREAD, "row_gain_db": ROW_GAIN_DB,
               **WEDGE_ACOUSTICS}
FITTED: dict[str, dict] = {"ARIS Explorer 3000": ARIS_FITTED, "Gemini 720i": ARIS_FITTED}
ACOUSTICS_KINDS = ("fitted", "plain")


def acoustics_for(spec: SonarSpec, params: AcousticParams, acoustics: str = "fitted") -> AcousticParams:
    """The scenario's `params` with this sonar's fitted acoustics over them ("fitted"), or as they are
    ("plain": the simulator before stop 38, and every sonar without a fit: the P900, the profilers)."""
    if acoustics not in ACOUSTICS_KINDS:
        raise ValueError(f"unknown acoustics {acoustics!r}; known: {', '.join(ACOUSTICS_KINDS)}")
    fit = FITTED.get(spec.model) if acoustics == "fitted" else None
    return replace(params, **fit) if fit else params
