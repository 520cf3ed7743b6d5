"""How each sonar writes its pings: the recording chain from the beamformer's intensities to the stored
samples. ARIS and Gemini software store 8-bit samples, compressed after the operator's gain (the ARIS
file format's 8-bit frames; Gemini's GLF ping lines), so a simulated ping of those sonars is stored the
same way: the simulator's float intensities go through the chain fitted to the real ARIS watertank
frames (PICTURE_8BIT: a low power of intensity, realism_fit.fit_power_law_chain and fit_picture_chain; the
log chain and stop 27's full-scale chain are kept beside it). Sonars whose software records wider
samples (BlueView's 16-bit magnitudes, the profiler's ranges) keep the linear 16-bit counts. The chain is
fitted on ARIS only: the Gemini shares it for want of real Gemini frames to fit (an assumption,
documented here and in the issue-16 note). None of it is a pasted texture.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..sonar.frame import SonarSpec


@dataclass(frozen=True)
class EightBitChain:
    """How an imaging sonar writes its 8-bit pictures: intensity in dB, `dynamic_db` of it mapped onto
    0-255 from the frame's `floor_pct` percentile up (ARIS software writes log-compressed 8-bit frames;
    a linear stretch instead leaves the floor black under bright objects). Fitted to the real watertank
    frames by realism_fit.fit_eight_bit_chain; None of it is a pasted texture."""
    floor_pct: float = 1.0
    dynamic_db: float = 40.0

    def __call__(self, f: np.ndarray, valid: np.ndarray) -> np.ndarray:
        db = 10 * np.log10(np.maximum(f, 1e-12))
        lo = np.percentile(db[valid], self.floor_pct)
        out = np.clip((db - lo) / self.dynamic_db * 255, 0, 255).astype(np.uint8)
        out[~valid] = 0
        return out


@dataclass(frozen=True)
class PowerLawChain:
    """8-bit pictures as a power of intensity: intensity**gamma mapped onto 0-255 from the frame's
    `lo_pct` percentile to its `hi_pct` percentile. The real ARIS pictures' floor patches are skewed to
    the bright side, the log chain's to the dark side (the patch discriminator's second giveaway): the
    log of fully developed speckle has skewness -0.85, its 0.2th power -0.25, and the scene's own
    variations then leave the simulated patches skewed bright as the real ones (median 0.24 against
    0.18 on the fitting frames). gamma -> 0 tends to the log chain. Fitted by
    realism_fit.fit_power_law_chain on the fitting frames. hi_level: the 8-bit level the `hi_pct`
    percentile is written at (255: every picture stretched to full scale; the real tank pictures' 99.8th
    percentile sits at a median 212, tank.TANK_CHAIN)."""
    gamma: float = 0.2
    hi_pct: float = 99.8
    lo_pct: float = 0.0
    hi_level: float = 255.0

    def __call__(self, f: np.ndarray, valid: np.ndarray) -> np.ndarray:
        v = np.maximum(f, 0.0) ** self.gamma
        lo, hi = np.percentile(v[valid], [self.lo_pct, self.hi_pct])
        out = np.clip((v - lo) / max(hi - lo, 1e-12) * self.hi_level, 0, 255).astype(np.uint8)
        out[~valid] = 0
        return out


LOG_8BIT = EightBitChain(1.0, 40.0)       # fitted: see realism_fit.fit_eight_bit_chain and the issue-16 note
# the power law fitted by realism_fit.fit_power_law_chain on 30 real frames (files[5::20]; three of them are
# also among the 60 the realism figures use). Alone it put the floor mean 25 % off the real (the log
# chain: 7 %); with the fitted beam crosstalk and range-row interference (tank.py) the floor is 12 % off
# and every statistic within 20 %, and both discriminators' AUC is lower than with the log chain, on
# the fitting frames and on the 60 (benchmarks/bench_realism.py): so it is the chain in use.
POWER_8BIT = PowerLawChain(0.2, 99.8)
ARIS_8BIT = POWER_8BIT                    # stop 27's chain: every picture stretched to full scale
# The chain in use since stop 38 (the tank pictures' chain, tank.TANK_CHAIN, fitted there): the power law
# at gamma 0.17 with the frame's 99.8th percentile written at level 212, as the real pictures are, not 255.
PICTURE_8BIT = PowerLawChain(0.17, 99.8, 0.0, 212.0)


@dataclass(frozen=True)
class LinearIntensity:
    """The beamformer's intensities kept as float32, with no storage limit: for pings a picture chain is
    applied to later, after they are drawn as a fan (tank.display_fan). The 16-bit counts clip at 65535,
    which on the tank scene's brightest returns held up to 1.2 % of a ping's cells: the chain then wrote
    all of them at its top level and nothing above, where the real pictures hold a tail up to 255."""

    def __call__(self, f: np.ndarray, valid: np.ndarray) -> np.ndarray:
        return np.maximum(f, 0.0).astype(np.float32)


Chain = EightBitChain | PowerLawChain | LinearIntensity


# the chain each sonar's software records with (None: linear 16-bit counts, as the simulator always wrote)
RECORDINGS: dict[str, Chain | None] = {"ARIS Explorer 3000": PICTURE_8BIT, "Gemini 720i": PICTURE_8BIT}
RECORDING_KINDS = ("native", "full-scale", "linear16")


def recording_for(spec: SonarSpec, recording: str = "native") -> Chain | None:
    """The chain a simulated dive of this sonar is stored with: "native" (what its software writes, as
    fitted to the real pictures), "full-scale" (stop 27's chain, which stretched every ping to 255: the dives
    of stops 27-37, kept to compare against) or "linear16" (the 16-bit linear counts of simulators before
    the 8-bit chain)."""
    if recording == "linear16":
        return None
    if recording not in RECORDING_KINDS:
        raise ValueError(f"unknown recording {recording!r}; known: {', '.join(RECORDING_KINDS)}")
    chain = RECORDINGS.get(spec.model)
    return ARIS_8BIT if recording == "full-scale" and chain is not None else chain


def record(counts: np.ndarray, chain: Chain | None) -> np.ndarray:
    """A ping's intensities (bins x beams, the simulator's counts) -> the samples the sonar stores."""
    if chain is None:
        return np.clip(counts, 0, 65535).astype(np.uint16)
    return chain(counts, np.ones(counts.shape, bool))
