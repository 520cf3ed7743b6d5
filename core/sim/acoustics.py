"""Image formation of an imaging sonar: what a ping of a forward-looking (or profiling) sonar records.

Per ping, for every beam (bearing theta) the returns from all elevations phi inside the
vertical aperture are summed into the range bin of their slant range: this is the elevation
ambiguity that acoustic structure from motion has to resolve.

- Seabed: bin-driven. For each (bin, beam) the elevation where the range sphere meets the
  height field is found by bisection; the energy is the integral over the elevation beam
  pattern (|dphi/dr| per bin) times Lambertian backscatter cos^2(incidence) and the albedo.
- Objects: ray-driven. Rays on a fine elevation grid are cast where objects are; the first
  hit wins, so objects hide what lies behind them (acoustic shadows, also on the seabed).
  Smooth flat faces reflect specularly (almost nothing returns off-normal) and their
  corners and ends act as point scatterers (Fig. 8i of the active-labelling paper).
- Losses: two-way spherical spreading (40 log r) and absorption (2 alpha r), partially made
  up by time-varying gain (TVG of tvg_exponent*10 log r), so echoes weaken with range.
- Multipath: an attenuated copy of each object echo via the sea surface, imaged at the
  longer range (|SP| + |PS'|)/2, S' the sonar mirrored in the surface.
- Sonar: per-transducer sensitivity and fan-edge roll-off (the insonification pattern),
  range/azimuth point-spread blur, multiplicative speckle (Gamma with L looks: L = 1 is
  exponential intensity, i.e. Rayleigh amplitude; with a grain, coherent_speckle: correlated over
  the resolution cell as real speckle is), beam crosstalk (each return leaking into the other beams at
  its range: the streaks across beams), interference common to all beams at one range (the rows that
  light up across the fan), additive noise amplified by TVG.
Output is the recorded polar frame, bins x beams: 16-bit linear counts, or the 8-bit compressed samples
of sonars whose software writes those (recording.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import zlib

import cv2
import numpy as np

from ..sonar.frame import Mounting, SonarSpec
from ..sonar.nav import Pose
from .raycast import MeshIndex
from .receiver import add_crosstalk, coherent_speckle
from .recording import Chain, record
from .scene import Scene


@dataclass(frozen=True)
class AcousticParams:
    absorption_db_per_m: float = 0.12     # ~720 kHz in sea water
    tvg_exponent: float = 3.6             # TVG makes up 36 log r of the 40 log r spreading
    lambert_exponent: float = 1.3         # backscatter ~ cos^k(incidence): 2 is Lambert's law, rough beds lower
    r_ref: float = 5.0                    # range at which the loss factor is 1
    elevation_samples: int = 160          # object rays per beam over the extended aperture
    seabed_coarse: int = 10               # coarse elevation samples to bracket the seabed root
    seabed_iters: int = 8                 # bisection steps
    aperture_extent: float = 0.8          # rays cover +-extent*aperture (beam pattern tails)
    sensitivity_spread: float = 0.12      # per-transducer gain spread (insonification pattern)
    stave_ripple: float = 0.08            # periodic gain ripple across beams
    edge_rolloff: float = 1.5             # cos(pi/2 * theta / half_fov)^k at the fan edges
    psf_range_bins: float = 1.2
    psf_beams: float = 0.6
    speckle_looks: float = 1.0            # Gamma law; 0 disables speckle
    # the speckle's grain (coherent_speckle): Gaussian sigma, in bins and beams, of the amplitude point
    # spread over which neighbouring cells share scatterers; 0 and 0: independent cells (the old law)
    speckle_grain_bins: float = 0.0
    speckle_grain_beams: float = 0.0
    # Rician speckle (coherent_speckle): coherent-to-diffuse power K = coherent_share * (echo / the frame's
    # median echo), so bright returns are smoother; 0: fully developed speckle everywhere (the old law)
    coherent_share: float = 0.0
    # beam crosstalk: each return leaks into the other beams at its range (the beamformer's or lens's
    # sidelobes and the receive channels' coupling), at this level one beam off, falling as 1/offset
    # beyond; None: no crosstalk (the old law). See crosstalk_kernel.
    crosstalk_db: float | None = None
    # interference common to all beams at one range (another sonar's or a DVL's ping, the transmit
    # pulse's reverberation in a tank): a per-ping log-normal gain per range bin of this spread in dB,
    # correlated over the pulse (psf_range_bins); 0: none
    row_gain_db: float = 0.0
    noise_floor: float = 1.5e-4           # mean additive noise energy (before gain)
    multipath_gain: float = 0.15
    specular_exponent: float = 60.0
    corner_gain: float = 0.004            # point-scatter strength of corners/ends (x reflectivity)
    object_gain: float = 1.0
    seabed_gain: float = 1.0
    gain: float = 4.0e5                   # energy -> 16-bit counts
    feature_margin_db: float = 6.0        # a feature is visible when this far above the background
    occlusion_tolerance: float = 0.12     # m: a first hit this close in front of a feature is its own surface


@dataclass
class FrameTruth:
    """Ground truth of one simulated ping."""

    object_mask: np.ndarray                               # (bins, beams) int16: object index + 1, 0 none
    features: list[dict] = field(default_factory=list)    # per target feature: object, id, xyz, r, theta, phi, visible, snr_db
    informative: bool = False
    objects: list[dict] = field(default_factory=list)     # per object: name, class, position, yaw


def informative_rule(features: list[dict], n_features: dict[int, int], min_visible: int = 3,
                     min_fraction: float = 0.6) -> bool:
    """A frame is informative when, for some target object, at least max(min(3, n), ceil(0.6 n)) of its
    n defining features return above the background with margin, unshadowed and inside the aperture.
    (The paper's expert rule: enough well-defined features to identify the object.)"""
    for obj, n in n_features.items():
        vis = sum(1 for f in features if f["object"] == obj and f["visible"])
        need = max(min(min_visible, n), int(np.ceil(min_fraction * n)))
        if n and vis >= need:
            return True
    return False


def sensitivity_pattern(spec: SonarSpec, bearings: np.ndarray, p: AcousticParams) -> np.ndarray:
    """Per-beam gain of this sonar unit (fixed per model, like real transducer staves)."""
    rng = np.random.default_rng(zlib.crc32(spec.model.encode()))
    n = bearings.size
    g = 1 + p.sensitivity_spread * rng.standard_normal(n)
    g *= 1 + p.stave_ripple * np.sin(2 * np.pi * np.arange(n) / 16.0)
    half = max(spec.fov_h / 2, 1e-6)
    g *= np.cos(np.clip(np.pi / 2 * bearings / (half * 1.15), -1.5, 1.5)) ** p.edge_rolloff
    return np.clip(g, 0.05, None)


class SonarSimulator:
    """Renders pings of one sonar in one scene."""

    def __init__(self, scene: Scene, spec: SonarSpec, mounting: Mounting, params: AcousticParams | None = None,
                 seed: int = 0, bearings: np.ndarray | None = None, ranges: np.ndarray | None = None,
                 recording: Chain | None = None):
        self.scene, self.spec, self.mounting = scene, spec, mounting
        self.recording = recording          # how the sonar stores its samples (recording.py); None: 16-bit
        self.p = params or AcousticParams()
        self.rng = np.random.default_rng(seed)
        self.bearings = spec.bearings() if bearings is None else np.asarray(bearings, float)
        self.ranges = spec.ranges() if ranges is None else np.asarray(ranges, float)
        self.dr = float(np.mean(np.diff(self.ranges))) if self.ranges.size > 1 else 1.0
        self.sensitivity = sensitivity_pattern(spec, self.bearings, self.p)
        ext = self.p.aperture_extent * spec.aperture_v
        self.phi_grid = np.linspace(-ext, ext, self.p.elevation_samples)
        self.dphi = float(self.phi_grid[1] - self.phi_grid[0])
        self._static_index = None

    # --- helpers ----------------------------------------------------------------------
    def elevation_pattern(self, phi: np.ndarray) -> np.ndarray:
        """Gaussian elevation beam with the aperture as its -3 dB full width."""
        return np.exp(-4 * np.log(2) * (phi / self.spec.aperture_v) ** 2)

    def loss(self, r: np.ndarray) -> np.ndarray:
        p = self.p
        r = np.maximum(r, 0.1)
        return (p.r_ref / r) ** (4 - p.tvg_exponent) * 10 ** (-2 * p.absorption_db_per_m * (r - p.r_ref) / 10)

    def _dirs(self, R: np.ndarray, theta: np.ndarray, phi: np.ndarray) -> np.ndarray:
        c = np.cos(phi)
        d = np.stack([c * np.cos(theta), c * np.sin(theta), np.sin(phi)], -1)
        return d @ R.T

    # --- one ping ----------------------------------------------------------------------
    def render(self, t_s: float, pose: Pose) -> tuple[np.ndarray, FrameTruth]:
        p = self.p
        T = pose.matrix() @ self.mounting.matrix()
        R, o = T[:3, :3], T[:3, 3]
        nb, nm = self.ranges.size, self.bearings.size
        meshes = [obj.world_mesh(t_s) for obj in self.scene.objects]
        index = MeshIndex([m.triangles() for m in meshes])

        E_obj, obj_id, shadow_t = self._objects(R, o, index, meshes)
        E_obj *= p.object_gain
        E_sb = self._seabed(R, o, shadow_t) * p.seabed_gain
        truth_feats, n_feats = self._corners(t_s, R, o, index, E_obj, obj_id)
        E_vol = self._volume()

        E = E_sb + E_obj + E_vol
        E = cv2.GaussianBlur(E.astype(np.float32), (0, 0), sigmaX=p.psf_beams, sigmaY=p.psf_range_bins)
        E_obj_b = cv2.GaussianBlur(E_obj.astype(np.float32), (0, 0), sigmaX=p.psf_beams, sigmaY=p.psf_range_bins)
        if p.crosstalk_db is not None:
            E = add_crosstalk(E, p.crosstalk_db)
        level = None
        if p.coherent_share > 0:            # each cell's echo against the frame's typical one
            lit = E[E > 0]
            level = E / max(float(np.median(lit)) if lit.size else 1.0, 1e-12)
        E *= self.sensitivity[None, :].astype(np.float32)
        if p.speckle_looks > 0 and (p.speckle_grain_bins > 0 or p.speckle_grain_beams > 0):
            E *= coherent_speckle(self.rng, E.shape, p.speckle_looks, p.speckle_grain_bins, p.speckle_grain_beams,
                                  level, p.coherent_share)
        elif p.speckle_looks > 0:
            E *= self.rng.gamma(p.speckle_looks, 1.0 / p.speckle_looks, E.shape).astype(np.float32)
        if p.row_gain_db > 0:
            from scipy.ndimage import gaussian_filter1d
            g = self.rng.standard_normal(nb)
            if p.psf_range_bins > 0:
                g = gaussian_filter1d(g, p.psf_range_bins)
                g /= max(float(np.std(g)), 1e-9)
            E *= (10 ** (p.row_gain_db * g / 10)).astype(np.float32)[:, None]
        noise_mean = p.noise_floor * (0.3 + self.ranges / max(self.ranges[-1], 1e-6))
        E += (self.rng.exponential(1.0, E.shape) * noise_mean[:, None]).astype(np.float32)
        img = record(E * p.gain, self.recording)

        bg = E_sb_blur = cv2.GaussianBlur(E_sb.astype(np.float32), (0, 0), sigmaX=p.psf_beams, sigmaY=p.psf_range_bins)
        bg = E_sb_blur + noise_mean[:, None].astype(np.float32)
        ids = cv2.dilate(obj_id.astype(np.uint16), np.ones((3, 3), np.uint8))
        mask = np.where(E_obj_b > 0.5 * bg, ids, 0).astype(np.int16)
        for f in truth_feats:
            if f["bin"] is not None:
                i, j = f["bin"], f["beam"]
                snr = 10 * np.log10(max(E_obj_b[i, j] + bg[i, j], 1e-12) / max(bg[i, j], 1e-12))
                f["snr_db"] = float(snr)
                f["visible"] = bool(f["visible"] and snr >= p.feature_margin_db)
            del f["bin"], f["beam"]
        truth = FrameTruth(mask, truth_feats, informative_rule(truth_feats, n_feats))
        for k, obj in enumerate(self.scene.objects):
            Rk, pk = obj.pose_at(t_s)
            truth.objects.append({"index": k, "name": obj.name, "class": obj.class_name, "position": pk.tolist(),
                                  "yaw": float(np.arctan2(Rk[1, 0], Rk[0, 0]))})
        return img, truth

    def _seabed(self, R: np.ndarray, o: np.ndarray, shadow_t: np.ndarray) -> np.ndarray:
        """Seabed energy per (bin, beam): rays on the elevation grid meet the height field (Newton),
        then per beam the elevation phi*(r) of each range bin is interpolated, so every bin between
        the nearest and farthest seabed return is filled (|dphi/dr| is the energy per bin)."""
        p, sb = self.p, self.scene.seabed
        TH, PH = np.meshgrid(self.bearings, self.phi_grid, indexing="ij")
        d = self._dirs(R, TH, PH)                                      # (beams, phis, 3)
        dz = d[..., 2]
        down = dz > 1e-3
        h0 = float(sb.height(o[0], o[1]))
        t = np.where(down, (h0 - o[2]) / np.where(down, dz, 1.0), np.inf)
        t = np.clip(t, 0, self.ranges[-1] * 2)
        eps = 0.05
        for _ in range(4):
            q = o + t[..., None] * d
            g = q[..., 2] - sb.height(q[..., 0], q[..., 1])
            q2 = q + eps * d
            g2 = q2[..., 2] - sb.height(q2[..., 0], q2[..., 1])
            slope = np.where(np.abs(g2 - g) > 1e-9, (g2 - g) / eps, dz)
            t = np.clip(t - g / np.where(np.abs(slope) > 1e-3, slope, 1e-3), 0, self.ranges[-1] * 2)
        q = o + t[..., None] * d
        hit = down & (np.abs(q[..., 2] - sb.height(q[..., 0], q[..., 1])) < 0.05)
        nm, nb = self.bearings.size, self.ranges.size
        E = np.zeros((nb, nm))
        r = self.ranges
        pencil: list = []
        for b in range(nm):
            ok = hit[b]
            if ok.sum() < 2:
                continue
            rho, ph = t[b, ok], self.phi_grid[ok]
            order = np.argsort(rho)
            rho, ph = rho[order], ph[order]
            inside = (r >= rho[0]) & (r <= rho[-1])
            if inside.sum() < 2:
                # a pencil beam (a profiler's 1 deg): every elevation meets the bed within one bin, so the
                # whole elevation integral lands at the mean range (split between its two nearest bins)
                pencil.append((b, rho, ph))
                continue
            phi_r = np.interp(r[inside], rho, ph)
            dphi_dr = np.abs(np.gradient(phi_r, r[inside])) if inside.sum() > 1 else np.full(1, self.dphi / self.dr)
            dirs = self._dirs(R, np.full(phi_r.shape, self.bearings[b]), phi_r)
            qq = o + r[inside, None] * dirs
            n = sb.normal(qq[:, 0], qq[:, 1])
            cos_i = np.abs((dirs * n).sum(-1))
            e = sb.albedo(qq[:, 0], qq[:, 1]) * sb.roughness * cos_i**p.lambert_exponent * self.elevation_pattern(phi_r) * dphi_dr
            e *= self.loss(r[inside])
            # acoustic shadow: an object hit on this (beam, phi) ray nearer than the seabed bin
            j = np.clip(np.rint((phi_r - self.phi_grid[0]) / self.dphi).astype(np.int64), 0, self.phi_grid.size - 1)
            e[shadow_t[b, j] < r[inside] - 2 * self.dr] = 0.0
            E[inside, b] = e
        if pencil:
            self._seabed_pencil(E, pencil, R, o, shadow_t)
        return E

    def _seabed_pencil(self, E, pencil, R, o, shadow_t) -> None:
        """Beams whose whole elevation integral falls within one range bin, all at once."""
        p, sb = self.p, self.scene.seabed
        b = np.array([x[0] for x in pencil])
        w = [self.elevation_pattern(x[2]) for x in pencil]
        rr = np.array([np.average(x[1], weights=wk) for x, wk in zip(pencil, w)])
        phm = np.array([np.average(x[2], weights=wk) for x, wk in zip(pencil, w)])
        wsum = np.array([wk.sum() for wk in w])
        d = self._dirs(R, self.bearings[b], phm)
        q = o + rr[:, None] * d
        cos_i = np.abs((d * sb.normal(q[:, 0], q[:, 1])).sum(-1))
        j = np.clip(np.rint((phm - self.phi_grid[0]) / self.dphi).astype(np.int64), 0, self.phi_grid.size - 1)
        lit = shadow_t[b, j] >= rr - 2 * self.dr
        e = sb.albedo(q[:, 0], q[:, 1]) * sb.roughness * cos_i**p.lambert_exponent * wsum * self.dphi / self.dr
        e = e * self.loss(rr) * lit
        self._splat(E, rr, b, e, None, None, None)

    def _objects(self, R, o, index: MeshIndex, meshes) -> tuple[np.ndarray, np.ndarray]:
        p = self.p
        nb, nm = self.ranges.size, self.bearings.size
        E = np.zeros((nb, nm))
        best = np.zeros((nb, nm))
        ids = np.zeros((nb, nm), np.int64)
        shadow_t = np.full((nm, self.phi_grid.size), np.inf)
        if not meshes:
            return E, ids, shadow_t
        # candidate (beam, phi) pairs: where some object's bounding sphere is
        TH, PH = np.meshgrid(self.bearings, self.phi_grid, indexing="ij")
        d = self._dirs(R, TH, PH)                                   # (beams, phis, 3)
        oc = index.centers - o
        dist = np.linalg.norm(oc, axis=1)
        proj = d @ oc.T
        d2 = dist**2 - proj**2
        cand = ((d2 <= index.radii**2) & (proj > -index.radii) & (dist - index.radii < self.ranges[-1])).any(-1)
        if not cand.any():
            return E, ids, shadow_t
        bi, pj = np.nonzero(cand)
        dirs = d[bi, pj]
        t, k, n = index.first_hit(o, dirs, t_max=float(self.ranges[-1]) + 1)
        shadow_t[bi, pj] = t
        ok = np.isfinite(t)
        bi, pj, dirs, t, k, n = bi[ok], pj[ok], dirs[ok], t[ok], k[ok], n[ok]
        hit = o + t[:, None] * dirs
        above = hit[:, 2] <= self.scene.seabed.height(hit[:, 0], hit[:, 1]) + 0.02
        bi, pj, dirs, t, k, n, hit = bi[above], pj[above], dirs[above], t[above], k[above], n[above], hit[above]
        cos_i = np.abs((dirs * n).sum(-1))
        refl = np.array([obj.reflectivity for obj in self.scene.objects])[k]
        spec = np.array([obj.specular for obj in self.scene.objects])[k]
        diffuse = cos_i**2
        mirror = np.exp(-p.specular_exponent * (1 - cos_i))
        sigma = np.where(spec, 0.03 * diffuse + mirror, diffuse + 0.5 * mirror)
        w = refl * sigma * self.elevation_pattern(self.phi_grid[pj]) * (self.dphi / self.dr) * self.loss(t)
        self._splat(E, t, bi, w, best, ids, k + 1)
        if p.multipath_gain > 0:
            o_m = o.copy()
            o_m[2] = 2 * self.scene.surface_z - o[2]
            r_g = (t + np.linalg.norm(hit - o_m, axis=1)) / 2
            self._splat(E, r_g, bi, w * p.multipath_gain * (t / np.maximum(r_g, 1e-6)) ** 2, None, None, None)
        return E, ids, shadow_t

    def _splat(self, E, r, beam, w, best, ids, obj) -> None:
        fb = (r - self.ranges[0]) / self.dr
        b0 = np.floor(fb).astype(np.int64)
        a = fb - b0
        for off, ww in ((0, 1 - a), (1, a)):
            bb = b0 + off
            ok = (bb >= 0) & (bb < E.shape[0])
            np.add.at(E, (bb[ok], beam[ok]), (w * ww)[ok])
        if best is not None:
            bb = np.clip(np.rint(fb).astype(np.int64), 0, E.shape[0] - 1)
            inside = (fb >= -0.5) & (fb < E.shape[0] - 0.5)
            order = np.argsort(w[inside])
            bi, be, kk, wv = bb[inside][order], beam[inside][order], obj[inside][order], w[inside][order]
            upd = wv > best[bi, be]
            best[bi[upd], be[upd]] = wv[upd]
            ids[bi[upd], be[upd]] = kk[upd]

    def _corners(self, t_s, R, o, index: MeshIndex, E_obj, obj_id) -> tuple[list[dict], dict[int, int]]:
        p = self.p
        feats: list[dict] = []
        n_feats: dict[int, int] = {}
        for k, obj in enumerate(self.scene.objects):
            pts = obj.world_features(t_s)
            if not len(pts):
                continue
            if obj.is_target:
                n_feats[k] = len(pts)
            v = (pts - o) @ R                                    # world -> sonar frame
            r = np.linalg.norm(v, axis=1)
            th = np.arctan2(v[:, 1], v[:, 0])
            ph = np.arctan2(v[:, 2], np.hypot(v[:, 0], v[:, 1]))
            dirs = (pts - o) / np.maximum(r[:, None], 1e-9)
            t_hit, _, _ = index.first_hit(o, dirs, t_max=float(r.max()) + 1)
            unocc = t_hit >= r - p.occlusion_tolerance
            in_fov = (th >= self.bearings[0]) & (th <= self.bearings[-1]) & (r >= self.ranges[0]) & (r <= self.ranges[-1])
            ext = np.abs(ph) <= p.aperture_extent * self.spec.aperture_v
            w = p.corner_gain * obj.reflectivity * self.elevation_pattern(ph) * self.loss(r) / self.dr
            ret = unocc & in_fov & ext
            if ret.any():
                beam = np.clip(np.rint(np.interp(th[ret], self.bearings, np.arange(self.bearings.size))).astype(np.int64),
                               0, self.bearings.size - 1)
                self._splat(E_obj, r[ret], beam, w[ret], None, None, None)
                bb = np.clip(np.rint((r[ret] - self.ranges[0]) / self.dr).astype(np.int64), 0, E_obj.shape[0] - 1)
                obj_id[bb, beam] = k + 1
            if not obj.is_target:
                continue
            for i in range(len(pts)):
                # visible where the image can show it: unoccluded, in the fan, and within the elevation extent
                # the image formation renders (the soft beam pattern's tails, not the hard -3 dB aperture);
                # whether it stands out of the background is then the image's own contrast (snr, below)
                vis = bool(unocc[i] and in_fov[i] and ext[i])
                b = be = None
                if in_fov[i]:
                    b = int(np.clip(np.rint((r[i] - self.ranges[0]) / self.dr), 0, self.ranges.size - 1))
                    be = int(np.clip(np.rint(np.interp(th[i], self.bearings, np.arange(self.bearings.size))), 0,
                                     self.bearings.size - 1))
                feats.append({"object": k, "id": i, "xyz": pts[i].tolist(), "r": float(r[i]), "theta": float(th[i]),
                              "phi": float(ph[i]), "visible": vis, "occluded": bool(not unocc[i]),
                              "snr_db": None, "bin": b, "beam": be})
        return feats, n_feats

    def _volume(self) -> np.ndarray:
        nb, nm = self.ranges.size, self.bearings.size
        E = np.zeros((nb, nm))
        n = self.rng.poisson(self.scene.volume_scatter) if self.scene.volume_scatter > 0 else 0
        if n:
            i = self.rng.integers(0, nb, n)
            j = self.rng.integers(0, nm, n)
            E[i, j] += self.rng.exponential(0.05, n) * self.loss(self.ranges[i])
        return E
