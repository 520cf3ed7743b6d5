"""How like real sonar the simulator is, measured: discriminators trained to tell simulated from real fan
pictures (held-out ROC AUC by frame: 0.5 means they cannot), and the statistics a sonar engineer compares,
real beside simulated.

Both sides go through the same chain: 8-bit fan pictures (the real ones as the sonar wrote them, the
simulated ones by tank.display_fan), resampled to polar by the fan importer's own resampler, so no
difference comes from the pipeline; the floor's speckle is measured in the pictures themselves, where
resampling has not mixed neighbouring beams (frame_statistics). Patches (32 x 32) are drawn inside the fan. Discriminators: a
logistic regression on patch statistics (mean, spread, skew, percentiles, lag-1 correlation along range
and bearing, gradient energy) and a small CNN; 3 folds grouped by frame, never a frame on both sides.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Sequence

import numpy as np

from ..errors import InputError

PATCH = 32


def read_real_fans(folder, n: int, seed: int = 0) -> list[np.ndarray]:
    """n 8-bit fan pictures from a folder of them (or its images/ subfolder), evenly spread over it."""
    from ..io.fan_images import read_image
    from ..io.folder import list_images
    d = Path(folder)
    if (d / "images").is_dir():
        d = d / "images"
    if not d.is_dir():
        raise InputError(f"{folder}: not a folder of fan images")
    files = list_images(d)
    if len(files) < 4:
        raise InputError(f"{folder}: {len(files)} fan images; at least 4 are needed")
    return [_eight_bit(read_image(files[i])) for i in evaluation_frame_indices(len(files), n)]


def _eight_bit(a: np.ndarray) -> np.ndarray:
    return a if a.dtype == np.uint8 else (a / 257).astype(np.uint8)


def read_fitting_fans(folder, n_eval: int = 60) -> list[np.ndarray]:
    """The frames the simulator's parameters are fitted on: every 20th from the 5th (files[5::20]), less
    those among the n_eval that read_real_fans picks for the measurement, so no frame is on both sides
    (27 of the watertank's 600)."""
    from ..io.fan_images import read_image
    from ..io.folder import list_images
    d = Path(folder)
    files = list_images(d / "images" if (d / "images").is_dir() else d)
    return [_eight_bit(read_image(files[i])) for i in fitting_frame_indices(len(files), n_eval)]


def fitting_frame_indices(n_files: int, n_eval: int = 60) -> list[int]:
    """read_fitting_fans' frames by index: every 20th from the 5th, less read_real_fans' n_eval."""
    held = set(evaluation_frame_indices(n_files, n_eval))
    return [i for i in range(5, n_files, 20) if i not in held]


def evaluation_frame_indices(n_files: int, n: int = 60) -> list[int]:
    """read_real_fans' pick: n frames evenly spread over the folder."""
    return np.linspace(0, n_files - 1, min(n, n_files)).astype(int).tolist()


def to_polar(fan: np.ndarray, n_beams: int = 128) -> np.ndarray:
    from ..io.fan_images import FanResampler, detect_fan
    return FanResampler(detect_fan(fan), n_beams)(fan)


def sample_patches(fans: list[np.ndarray], per_frame: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(N, 32, 32) float32 patches wholly inside each fan, and the frame of each."""
    import cv2
    P, g = [], []
    for k, f in enumerate(fans):
        inside = cv2.erode((f > 0).astype(np.uint8), np.ones((PATCH + 3, PATCH + 3), np.uint8))
        h = PATCH // 2 + 1                      # erosion leaves the picture's own border: cut it off
        inside[:h], inside[-h:], inside[:, :h], inside[:, -h:] = 0, 0, 0, 0
        v, u = np.nonzero(inside)
        if v.size == 0:
            continue
        for j in rng.choice(v.size, size=min(per_frame, v.size), replace=False):
            r, c = v[j] - PATCH // 2, u[j] - PATCH // 2
            P.append(f[r:r + PATCH, c:c + PATCH].astype(np.float32))
            g.append(k)
    return np.array(P), np.array(g)


def patch_statistics(P: np.ndarray) -> np.ndarray:
    """Per patch: mean, std, skewness, 10/50/90th percentiles, lag-1 correlations, gradient energy."""
    x = P.reshape(len(P), -1)
    m, s = x.mean(1), x.std(1) + 1e-6
    z = (P - m[:, None, None]) / s[:, None, None]
    skew = (z ** 3).mean((1, 2))
    c_r = (z[:, 1:, :] * z[:, :-1, :]).mean((1, 2))
    c_b = (z[:, :, 1:] * z[:, :, :-1]).mean((1, 2))
    grad = np.abs(np.diff(P, axis=1)).mean((1, 2)) + np.abs(np.diff(P, axis=2)).mean((1, 2))
    q = np.percentile(x, [10, 50, 90], axis=1).T
    return np.column_stack([m, s, skew, q, c_r, c_b, grad])


def _folds(groups: np.ndarray, y: np.ndarray, k: int = 3, seed: int = 0):
    from sklearn.model_selection import StratifiedGroupKFold
    return StratifiedGroupKFold(n_splits=k, shuffle=True, random_state=seed).split(groups, y, groups)


def auc_statistics(P: np.ndarray, y: np.ndarray, groups: np.ndarray) -> float:
    from sklearn.linear_model import LogisticRegression
    from sklearn.metrics import roc_auc_score
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    X = patch_statistics(P)
    score = np.zeros(len(y))
    for tr, te in _folds(groups, y):
        clf = make_pipeline(StandardScaler(), LogisticRegression(max_iter=2000)).fit(X[tr], y[tr])
        score[te] = clf.predict_proba(X[te])[:, 1]
    return float(roc_auc_score(y, score))


def auc_cnn(P: np.ndarray, y: np.ndarray, groups: np.ndarray, epochs: int = 8, seed: int = 0) -> float:
    import torch
    from sklearn.metrics import roc_auc_score
    from torch import nn
    torch.manual_seed(seed)
    X = torch.from_numpy((P / 255.0)[:, None].astype(np.float32))
    Y = torch.from_numpy(y.astype(np.float32))
    score = np.zeros(len(y))
    rng = np.random.default_rng(seed)
    for tr, te in _folds(groups, y, seed=seed):
        net = nn.Sequential(nn.Conv2d(1, 16, 3, padding=1), nn.ReLU(), nn.MaxPool2d(2),
                            nn.Conv2d(16, 32, 3, padding=1), nn.ReLU(), nn.MaxPool2d(2),
                            nn.Conv2d(32, 32, 3, padding=1), nn.ReLU(), nn.AdaptiveAvgPool2d(1), nn.Flatten(), nn.Linear(32, 1))
        opt = torch.optim.Adam(net.parameters(), 2e-3)
        for _ in range(epochs):
            order = rng.permutation(tr)
            for k in range(0, len(order), 64):
                b = order[k:k + 64]
                loss = nn.functional.binary_cross_entropy_with_logits(net(X[b])[:, 0], Y[b])
                opt.zero_grad()
                loss.backward()
                opt.step()
        with torch.inference_mode():
            score[te] = net(X[te])[:, 0].numpy()
    return float(roc_auc_score(y, score))


def _acf_length(polar: np.ndarray, axis: int, floor_only: bool = True) -> float:
    """Lag (pixels) where the normalised autocorrelation of the speckle along `axis` first falls below 1/e
    (the frame minus its local 15 x 15 mean: the grain, not the range profile or the objects' layout).
    floor_only: on the floor alone (_floor_highpass), as speckle is measured on a homogeneous scene;
    else on every pixel, where bright returns carry over half the high-passed energy (53 % of it on the
    real tank frames) and the length is mostly theirs (the frame's texture, objects included)."""
    a = _floor_highpass(polar) if floor_only else _highpass(polar)[0]
    return _first_below_e(a, axis)


def _first_below_e(a: np.ndarray, axis: int) -> float:
    n = a.shape[axis]
    F = np.fft.rfft(a, n=2 * n, axis=axis)
    acf = np.fft.irfft(F * np.conj(F), axis=axis).take(range(n), axis=axis).sum(axis=1 - axis)
    acf = acf / max(acf[0], 1e-12)
    below = np.nonzero(acf < np.exp(-1))[0]
    if not below.size:
        return float(n)
    k = int(below[0])
    return float(k - 1 + (acf[k - 1] - np.exp(-1)) / max(acf[k - 1] - acf[k], 1e-12))


def _floor_highpass(polar: np.ndarray, above: float = 1.5) -> np.ndarray:
    """_highpass on the floor only: 0 within 7 cells (the local mean's half-width) of a bright return, so
    neither it nor its pull on the local mean counts. A bright return: a 7 x 7 mean `above` times its
    row's median (a range in a polar frame; a picture row in a fan picture, whose range varies along it
    by 3.5 % out to the 30 deg fan's edges) (1.5 levels: about 10 dB in the tank pictures' power-law
    chain, gamma 0.17), so the speckle's own peaks and the floor's profile along range are not taken for one."""
    import cv2
    from scipy.ndimage import uniform_filter
    hp, ok = _highpass(polar)
    a = polar.astype(np.float64)
    inside = a > 0
    if not ok.any():
        return hp
    box = uniform_filter(a, 7) / np.maximum(uniform_filter(inside.astype(np.float64), 7), 1e-9)
    rows = np.array([np.median(r[r > 0]) if np.any(r > 0) else np.inf for r in a])
    bright = (inside & (box > above * rows[:, None])).astype(np.uint8)
    near = cv2.dilate(bright, np.ones((15, 15), np.uint8)) > 0
    return np.where(near, 0, hp)


def _highpass(polar: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The frame minus its local 15 x 15 mean, and where that is defined (inside the fan, away from its edge)."""
    from scipy.ndimage import uniform_filter
    a = polar.astype(np.float64)
    valid = a > 0
    w = uniform_filter(valid.astype(np.float64), 15)
    local = uniform_filter(np.where(valid, a, 0), 15) / np.maximum(w, 1e-9)
    ok = valid & (w > 0.99)
    return np.where(ok, a - local, 0), ok


def texture_by_level(polar: np.ndarray, block: int = 8) -> float:
    """How much smoother bright returns are than dim ones: the median std/mean of the brightest quarter
    of 8 x 8 blocks (wholly inside the fan) over that of the dimmest quarter; 1 where speckle is the same
    at every level. Real ARIS frames: about 0.6 (bright returns smooth, dim ones grainy)."""
    h, w = (polar.shape[0] // block) * block, (polar.shape[1] // block) * block
    b = polar[:h, :w].astype(np.float64).reshape(h // block, block, w // block, block).transpose(0, 2, 1, 3)
    b = b.reshape(-1, block * block)
    b = b[(b > 0).all(1)]
    if len(b) < 16:
        return float("nan")
    m = b.mean(1)
    cov = b.std(1) / np.maximum(m, 1e-9)
    lo, hi = np.percentile(m, [25, 75])
    return float(np.median(cov[m >= hi]) / max(np.median(cov[m <= lo]), 1e-9))


def streakiness(polar: np.ndarray) -> float:
    """How much whole range rows light up together across the beams: the spread of the rows' means of
    the high-passed frame over what independent pixels would give (std / sqrt(beams)); 1 for none.
    Real ARIS frames show such rows (interference and reverberation common to all beams)."""
    hp, ok = _highpass(polar)
    n = ok.sum(1)
    rows = n >= 32
    if rows.sum() < 8:
        return float("nan")
    rm = hp[rows].sum(1) / n[rows]
    return float(np.std(rm) / max(np.std(hp[ok]) / np.sqrt(np.mean(n[rows])), 1e-9))


def crosstalk_excess(polar: np.ndarray, gap: int = 12, off: int = 8) -> float:
    """How far a bright return's row stands above its neighbouring rows away from the return itself (8-bit
    levels, mean over rows holding a pixel of the frame's top 0.3 %): the streaks across beams that
    crosstalk draws. 0 for none."""
    a = polar.astype(np.float64)
    valid = a > 0
    if valid.sum() < 100:
        return float("nan")
    thr = np.percentile(a[valid], 99.7)
    bright = a > thr if (a > thr).any() else a >= thr          # strictly above: 8-bit ties at the percentile
    cols = np.arange(a.shape[1])
    out = []
    for i in np.nonzero(bright.any(1))[0]:
        if i < off or i + off >= a.shape[0] or bright[i - off].any() or bright[i + off].any():
            continue
        b = np.nonzero(bright[i])[0]
        far = (np.abs(cols[:, None] - b[None, :]).min(1) >= gap) & valid[i] & valid[i - off] & valid[i + off]
        if far.sum() < 16:
            continue
        out.append(a[i, far].mean() - 0.5 * (a[i - off, far].mean() + a[i + off, far].mean()))
    return float(np.mean(out)) if out else 0.0


def picture_statistics(fans: list[np.ndarray]) -> dict:
    """frame_statistics of 8-bit fan pictures: resampled to polar, the speckle measured on the pictures."""
    return frame_statistics([to_polar(f) for f in fans], fans)


def frame_statistics(polars: list[np.ndarray], pictures: list[np.ndarray] | None = None) -> dict:
    """Medians over frames of what a sonar engineer compares (8-bit polar frames). The speckle's lengths
    are measured on the floor of the fan `pictures` the polars were resampled from, where given (down
    their columns: along range; across their rows: across the beams, in picture pixels): resampling
    mixes neighbouring beams wherever its beams fall between the picture's own (on the real tank
    pictures the floor's length across 128 polar beams is 1.35, across 64 0.88, across 256 2.23; the
    simulated pictures, drawn on the resampler's grid, give 0.93 / 0.93 / 1.95, and along the pictures'
    rows the two agree: 1.51 and 1.45). The texture lengths, every pixel counted, are measured in the
    pictures too (before stop 48, in the polar frames: there the resampling lengthened the real pictures'
    texture as it did their floor's, and the simulated texture along range came out +17 / +23 / +23 % on
    the held-out frames against +11 / +16 / +15 % in the pictures). Without pictures, all on the polars."""
    floor_px, ar, ab, tr, tb, contrast, band, prof, streak, xtalk, tex = ([] for _ in range(11))
    for k, p in enumerate(polars):
        v = p[p > 0].astype(np.float64)
        if v.size < 100:
            continue
        cut = np.percentile(v, 90)
        floor_px.append(v[v <= cut][:: max(1, v.size // 2000)])
        q = p if pictures is None else pictures[k]
        ar.append(_acf_length(q, 0))
        ab.append(_acf_length(q, 1))
        tr.append(_acf_length(q, 0, floor_only=False))
        tb.append(_acf_length(q, 1, floor_only=False))
        contrast.append(np.percentile(v, 99.5) / max(np.median(v), 1.0))
        beam = np.array([c[c > 0].mean() if np.any(c > 0) else np.nan for c in p.T])
        band.append(np.nanstd(np.diff(beam)) / max(np.nanmean(beam), 1e-9))
        rows = np.array([r[r > 0].mean() if np.any(r > 0) else np.nan for r in p])
        streak.append(streakiness(p))
        xtalk.append(crosstalk_excess(p))
        tex.append(texture_by_level(p))
        prof.append(np.interp(np.linspace(0, 1, 50), np.linspace(0, 1, rows.size), np.nan_to_num(rows / np.nanmean(rows))))
    return {"floor": np.concatenate(floor_px), "speckle_range_px": float(np.median(ar)), "speckle_bearing_px": float(np.median(ab)),
            "texture_range_px": float(np.median(tr)), "texture_bearing_px": float(np.median(tb)),
            "object_floor_contrast": float(np.median(contrast)), "banding": float(np.median(band)),
            "floor_mean": float(np.mean(np.concatenate(floor_px))), "range_profile": np.median(prof, axis=0),
            "row_streaks": float(np.nanmedian(streak)), "crosstalk_excess": float(np.nanmean(xtalk)),
            "texture_by_level": float(np.nanmedian(tex))}


# what compare() puts side by side: the statistics, then the row streaks and crosstalk added with
# the crosstalk and interference of the simulator (realism_fit.fit_crosstalk)
STATISTICS = ("floor_mean", "speckle_range_px", "speckle_bearing_px", "texture_range_px", "texture_bearing_px",
              "object_floor_contrast", "banding", "row_streaks", "crosstalk_excess", "texture_by_level")


def compare(real: list[np.ndarray], sim: list[np.ndarray], per_frame: int = 24, seed: int = 0, cnn_epochs: int = 8) -> dict:
    """Discriminator AUCs and the statistics side by side (with relative differences to the real)."""
    from scipy.stats import ks_2samp
    rng = np.random.default_rng(seed)
    Pr, gr = sample_patches(real, per_frame, rng)
    Ps, gs = sample_patches(sim, per_frame, rng)
    P = np.concatenate([Pr, Ps])
    y = np.r_[np.zeros(len(Pr)), np.ones(len(Ps))]
    groups = np.r_[gr, gs + len(real)]
    sr, ss = picture_statistics(real), picture_statistics(sim)
    stats = {}
    for k in STATISTICS:
        stats[k] = {"real": round(sr[k], 4), "simulated": round(ss[k], 4),
                    "relative_difference": round((ss[k] - sr[k]) / max(abs(sr[k]), 1e-9), 3)}
    prof = float(np.mean(np.abs(ss["range_profile"] - sr["range_profile"])))
    ks = ks_2samp(sr["floor"], ss["floor"]).statistic
    within = [abs(v["relative_difference"]) <= 0.2 for v in stats.values()]
    return {"frames": {"real": len(real), "simulated": len(sim)}, "patches": {"real": int(len(Pr)), "simulated": int(len(Ps))},
            "auc_patch_statistics": round(auc_statistics(P, y, groups), 3),
            "auc_cnn": round(auc_cnn(P, y, groups, cnn_epochs, seed), 3),
            "floor_histogram_ks": round(float(ks), 3), "range_profile_mean_abs_difference": round(prof, 3),
            "statistics": stats, "statistics_within_20pct": int(sum(within)), "statistics_compared": len(within),
            "range_profile": {"real": [round(float(v), 3) for v in sr["range_profile"]],
                              "simulated": [round(float(v), 3) for v in ss["range_profile"]]}}


def realism(real_dir, n_frames: int = 60, seed: int = 0, sonar: str = "aris-3000", cnn_epochs: int = 8,
            chain="fitted", acoustics: dict | None = None, layout: str = "real", beams: str | None = None,
            debris: str = "shots", counts16: bool = False) -> dict:
    """The whole measurement: n_frames real pictures from real_dir against as many simulated ones, written
    by the 8-bit chain ("fitted": tank.TANK_CHAIN, the tank pictures'; a chain of tank's; None: the old
    linear stretch).
    `acoustics` overrides the tank simulator's fitted AcousticParams (to measure without a phenomenon).
    layout "real": simulated pings drawn in the real pictures' own layout (picture.py); "square": with
    square pixels in a frame of the real pictures' size (the measurement before stop 32). beams: how the
    real layout draws the beams (tank.BEAMS by default: "wedges", which takes tank.WEDGE_ACOUSTICS, the
    grain fitted so, under any `acoustics` given; "bilinear" the grain fitted before stop 37). debris: the
    tank scene's (tank.tank_scene: "shots" each ping a shot of the dataset's kinds, the wall always; "all"
    every kind in every ping, as before stop 48; "three" the scene before stop 36).
    counts16: the pings as 16-bit counts, clipped at 65535, as before stop 39 (tank.tank_simulator)."""
    from .tank import BEAMS, TANK_CHAIN, TANK_SHOTS, display_fan, simulated_tank_pings, tank_layout, tank_simulator
    if layout not in ("real", "square"):
        raise InputError(f"picture layout {layout!r}: give 'real' or 'square'")
    beams = beams or BEAMS
    real = read_real_fans(real_dir, n_frames, seed)
    shots = TANK_SHOTS if debris == "shots" else None
    simulator = tank_simulator(sonar, seed + 2, debris, beams=beams, counts16=counts16, **(acoustics or {}))
    pings, g = simulated_tank_pings(len(real), seed, sonar, size=(real[0].shape[1], real[0].shape[0]), simulator=simulator,
                                    yaw_swing=0.12 if debris == "three" else 0.3,
                                    shots=shots)
    ch = TANK_CHAIN if chain == "fitted" else chain
    pl = tank_layout(real, sonar, beams) if layout == "real" else None
    sim = [display_fan(p, g, ch, pl) for p in pings]
    out = {"sonar": sonar, "real": str(real_dir), "acoustics_overridden": acoustics or {}, "debris": debris,
           "shots": shots, "object_gain": simulator.p.object_gain, "seed": seed,
           "pings": "16-bit counts" if counts16 else "float intensities",
           "speckle_grain": [simulator.p.speckle_grain_bins, simulator.p.speckle_grain_beams],
           "eight_bit_chain": None if ch is None else {"kind": type(ch).__name__, **asdict(ch)},
           "picture_layout": layout if pl is None else
           {"kind": layout, "aspect": round(pl.fan.aspect, 4), "metres_per_row": round(pl.fan.metres_per_px, 5),
            "beams": "wedges" if pl.beam_wedges else "bilinear"}}
    return {**out, **compare(real, sim, seed=seed, cnn_epochs=cnn_epochs)}


def realism_over_seeds(real_dir, seeds: Sequence[int], **kw) -> dict:
    """realism() at each seed (other simulated pings, patches and CNN starts; the same real frames) and
    the medians of its headline figures: on the watertank frames the CNN AUC differs by up to 0.18 between
    seeds."""
    runs = [realism(real_dir, seed=s, **kw) for s in seeds]
    keys = ("auc_patch_statistics", "auc_cnn", "floor_histogram_ks", "statistics_within_20pct")
    return {"seeds": list(seeds), "median": {k: float(np.median([r[k] for r in runs])) for k in keys}, "runs": runs}
