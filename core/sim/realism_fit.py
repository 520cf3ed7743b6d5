"""Fitting the tank simulator's acoustics and 8-bit chain to real ARIS pictures (issue 16): each fit tries
candidate parameters, renders simulated tank pictures in the real pictures' layout, and keeps the candidates
whose statistics (realism.frame_statistics) or discriminator AUC (realism.compare) come closest to the real.
Run them on the fitting frames (realism.read_fitting_fans), never on the evaluation frames; the values go
into core/sim/tank.py by hand, with the command that found them (tools/fit_tank_acoustics.py)."""

from __future__ import annotations

import numpy as np

from .realism import compare, patch_statistics, picture_statistics, sample_patches


FITTED = ("floor_mean", "object_floor_contrast", "speckle_range_px", "speckle_bearing_px")


def fit_eight_bit_chain(real: list[np.ndarray], pings: list[np.ndarray], g,
                        floor_pcts=(0.5, 1.0, 2.0, 5.0), dynamic_dbs=(30.0, 35.0, 40.0, 45.0, 50.0)) -> dict:
    """The sonar's 8-bit log compression fitted to real pictures: the (floor percentile, dB range) whose
    simulated statistics are closest to the real ones (smallest worst relative difference over FITTED)."""
    from .tank import EightBitChain, display_fan, tank_layout
    layout = tank_layout(real)
    sr = picture_statistics(real)
    trials = []
    for fp in floor_pcts:
        for dyn in dynamic_dbs:
            ss = picture_statistics([display_fan(p, g, EightBitChain(fp, dyn), layout) for p in pings])
            worst = max(abs(ss[k] - sr[k]) / abs(sr[k]) for k in FITTED)
            trials.append((worst, fp, dyn))
    worst, fp, dyn = min(trials)
    return {"floor_pct": fp, "dynamic_db": dyn, "worst_relative_difference": round(float(worst), 3), "trials": len(trials)}


def fit_power_law_chain(real: list[np.ndarray], pings: list[np.ndarray], g, gammas=(0.15, 0.2, 0.25),
                        hi_pcts=(99.8,), lo_pcts=(0.0, 0.5, 1.0, 2.0, 5.0)) -> dict:
    """The power-law 8-bit chain (tank.PowerLawChain) fitted as fit_eight_bit_chain fits the log one: the
    (gamma, top and bottom percentiles) whose simulated statistics are closest to the real (smallest
    worst relative difference over FITTED)."""
    from .tank import PowerLawChain, display_fan, tank_layout
    layout = tank_layout(real)
    sr = picture_statistics(real)
    trials = []
    for ga in gammas:
        for hp in hi_pcts:
            for lp in lo_pcts:
                ss = picture_statistics([display_fan(p, g, PowerLawChain(ga, hp, lp), layout) for p in pings])
                trials.append((max(abs(ss[k] - sr[k]) / abs(sr[k]) for k in FITTED), ga, hp, lp))
    worst, ga, hp, lp = min(trials)
    return {"gamma": ga, "hi_pct": hp, "lo_pct": lp, "worst_relative_difference": round(float(worst), 3),
            "trials": len(trials)}


def _tank_fans(real: list[np.ndarray], n: int, seed: int, sonar: str):
    """fans(**acoustics): n simulated tank pictures drawn in the real pictures' size and layout, from a
    tank simulator (seed + 2) with those AcousticParams overridden: what every fit below compares."""
    from . import tank
    size, layout = (real[0].shape[1], real[0].shape[0]), tank.tank_layout(real, sonar)

    def fans(**acoustics) -> list[np.ndarray]:
        sim = tank.tank_simulator(sonar, seed + 2, **acoustics)
        return tank.simulated_tank_fans(n, seed, sonar, size, simulator=sim, layout=layout)
    return fans


def _grain_statistics(fans: list[np.ndarray], rng: np.random.Generator) -> dict:
    P, _ = sample_patches(fans, 24, rng)
    S = patch_statistics(P)
    st = picture_statistics(fans)
    return {"lag1_range": float(np.median(S[:, 6])), "lag1_bearing": float(np.median(S[:, 7])),
            "speckle_range_px": st["speckle_range_px"], "speckle_bearing_px": st["speckle_bearing_px"]}


def fit_speckle_grain(real: list[np.ndarray], n_sim: int = 20, sonar: str = "aris-3000",
                      grains_bins=(0.8, 1.0, 1.2), grains_beams=(0.0, 0.3, 0.5, 0.8), seed: int = 0) -> dict:
    """The speckle grain (AcousticParams.speckle_grain_bins/beams) fitted to real pictures: the pair whose
    simulated lag-1 correlations (range, bearing) and 1/e speckle lengths are closest to the real ones
    (smallest worst relative difference). Lag-1 along range was the patch discriminator's giveaway."""
    rng = np.random.default_rng(seed)
    want = _grain_statistics(real, rng)
    fans = _tank_fans(real, n_sim, seed, sonar)
    trials = []
    for gb in grains_bins:
        for gm in grains_beams:
            got = _grain_statistics(fans(speckle_grain_bins=gb, speckle_grain_beams=gm), rng)
            worst = max(abs(got[k] - want[k]) / abs(want[k]) for k in want)
            trials.append((worst, gb, gm, got))
    worst, gb, gm, got = min(trials, key=lambda t: t[0])
    return {"speckle_grain_bins": gb, "speckle_grain_beams": gm, "worst_relative_difference": round(float(worst), 3),
            "real": {k: round(v, 3) for k, v in want.items()}, "simulated": {k: round(v, 3) for k, v in got.items()},
            "trials": [{"bins": t[1], "beams": t[2], "worst": round(float(t[0]), 3),
                        **{k: round(v, 3) for k, v in t[3].items()}} for t in trials]}


def fit_banding(real: list[np.ndarray], n_sim: int = 20, sonar: str = "aris-3000",
                spreads=(0.08, 0.12, 0.16, 0.2, 0.24, 0.3), seed: int = 0) -> dict:
    """The per-transducer gain spread (AcousticParams.sensitivity_spread: the per-beam gain steps that
    show as banding) fitted to real pictures: the spread whose banding statistic is closest to the real."""
    want = picture_statistics(real)["banding"]
    fans = _tank_fans(real, n_sim, seed, sonar)
    trials = []
    for sp in spreads:
        got = picture_statistics(fans(sensitivity_spread=sp))["banding"]
        trials.append((abs(got - want) / want, sp, got))
    rel, sp, got = min(trials)
    return {"sensitivity_spread": sp, "banding_real": round(float(want), 4), "banding_simulated": round(float(got), 4),
            "relative_difference": round(float(rel), 3), "trials": len(trials)}


def fit_crosstalk(real: list[np.ndarray], n_sim: int = 20, sonar: str = "aris-3000",
                  levels_db=(-30.0, -27.0, -24.0, -21.0, -18.0), row_gains_db=(0.5, 1.0, 1.5, 2.0, 3.0),
                  seed: int = 0) -> dict:
    """Beam crosstalk and the interference common to all beams at one range (AcousticParams.crosstalk_db,
    row_gain_db) fitted to real pictures: the pair whose crosstalk excess and row streakiness are closest
    to the real ones (smallest worst relative difference)."""
    keys = ("crosstalk_excess", "row_streaks")
    sr = picture_statistics(real)
    fans = _tank_fans(real, n_sim, seed, sonar)
    trials = []
    for lv in levels_db:
        for rg in row_gains_db:
            ss = picture_statistics(fans(crosstalk_db=lv, row_gain_db=rg))
            trials.append((max(abs(ss[k] - sr[k]) / abs(sr[k]) for k in keys), lv, rg, {k: round(ss[k], 3) for k in keys}))
    worst, lv, rg, got = min(trials, key=lambda t: t[0])
    return {"crosstalk_db": lv, "row_gain_db": rg, "worst_relative_difference": round(float(worst), 3),
            "real": {k: round(sr[k], 3) for k in keys}, "simulated": got, "trials": len(trials)}


def fit_by_discriminator(real: list[np.ndarray], candidates: list[dict], sonar: str = "aris-3000", seed: int = 100) -> dict:
    """The candidate AcousticParams overrides whose simulated pictures the patch discriminator tells apart
    from these real ones least (its held-out AUC, as `compare` measures it, against as many simulated
    pings drawn in their layout). For what no single statistic pins."""
    fans = _tank_fans(real, len(real), seed, sonar)
    trials = [(compare(real, fans(**c), seed=0)["auc_patch_statistics"], k) for k, c in enumerate(candidates)]
    auc, k = min(trials)
    return {**candidates[k], "auc_patch_statistics": auc,
            "trials": [{**candidates[j], "auc": a} for a, j in trials]}


def fit_coherence(real: list[np.ndarray], shares=(0.0, 0.1, 0.25, 0.5, 0.75, 1.0), sonar: str = "aris-3000",
                  seed: int = 100) -> dict:
    """The Rician speckle's coherent share (AcousticParams.coherent_share), by the patch discriminator
    (fit_by_discriminator): texture_by_level asks for more smoothing than the pictures as a whole bear."""
    return fit_by_discriminator(real, [{"coherent_share": k} for k in shares], sonar, seed)


def fit_wedge_grain(real: list[np.ndarray], grains=((0.5, 0.3), (0.5, 0.5), (0.5, 0.7), (0.6, 0.5)),
                    sonar: str = "aris-3000", seed: int = 100) -> dict:
    """The speckle's grain (bins, beams) for pings drawn as wedges (tank.WEDGE_ACOUSTICS), by the patch
    discriminator: lag-1 along bearing, its giveaway, falls steeply with the grain across beams."""
    return fit_by_discriminator(real, [{"speckle_grain_bins": b, "speckle_grain_beams": m} for b, m in grains], sonar, seed)


def picture_top_level(real: list[np.ndarray], pct: float = 99.8) -> float:
    """The 8-bit level a real picture's `pct` percentile (inside its fan) sits at, median over pictures:
    212 on the tank's fitting frames, where a picture stretched to full scale would give 255."""
    return float(np.median([np.percentile(f[f > 0], pct) for f in real]))


def fit_picture_chain(real: list[np.ndarray], gammas=(0.15, 0.17, 0.2), pct: float = 99.8, sonar: str = "aris-3000",
                      seed: int = 100) -> dict:
    """The tank pictures' 8-bit chain (tank.TANK_CHAIN): the `pct` percentile written at the real pictures'
    level there (picture_top_level), and the power whose pictures the patch discriminator tells apart
    least from these, over as many simulated pings (rendered once: the chain comes after the ping)."""
    from .recording import PowerLawChain
    from .tank import display_fan, simulated_tank_pings, tank_layout, tank_simulator
    top = picture_top_level(real, pct)
    layout = tank_layout(real, sonar)
    pings, g = simulated_tank_pings(len(real), seed, sonar, (real[0].shape[1], real[0].shape[0]),
                                    simulator=tank_simulator(sonar, seed + 2))
    trials = []
    for ga in gammas:
        chain = PowerLawChain(ga, pct, 0.0, round(top))
        trials.append((compare(real, [display_fan(p, g, chain, layout) for p in pings], seed=0)["auc_patch_statistics"], ga))
    auc, ga = min(trials)
    return {"gamma": ga, "hi_pct": pct, "hi_level": round(top), "auc_patch_statistics": auc,
            "trials": [{"gamma": b, "auc": a} for a, b in trials]}
