"""Fitting a known object to the reconstructed landmarks (beyond the paper: its Fig. 10 "extrapolates"
the object; here the complete object is a CAD model placed by a fit, with a residual).

The operator's clicks say nothing of which model point a landmark is, so the association is searched:
every injective assignment of landmarks to the model's feature points (at most 6 of each: at most 720
assignments), each solved in closed form (Umeyama: rotation, translation and, for "similarity", a
scale), weighted by each landmark's certainty (1 / its largest variance). The best is the one with
the least weighted residual; a flat target also fits upside down, so among the equally good fits the
one standing on the seabed is taken; symmetric models have several equal fits, any of which places it.
"""

from __future__ import annotations

import itertools
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError, NotFound


@dataclass
class ObjectModel:
    name: str
    vertices: np.ndarray          # (V, 3) model frame (NED-like: z down, origin on the seabed)
    faces: np.ndarray             # (F, 3)
    features: np.ndarray          # (K, 3) the points an operator clicks (corners, joints)


@dataclass
class ObjectFit:
    model: str
    R: np.ndarray
    t: np.ndarray
    scale: float
    assignment: dict[int, int]    # landmark id -> model feature index
    rms_m: float
    mode: str

    def matrix(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.scale * self.R
        T[:3, 3] = self.t
        return T

    def to_dict(self) -> dict:
        return {"model": self.model, "matrix": self.matrix().tolist(), "scale": self.scale, "rms_m": self.rms_m,
                "assignment": {str(k): v for k, v in self.assignment.items()}, "mode": self.mode,
                "yaw_deg": float(np.degrees(np.arctan2(self.R[1, 0], self.R[0, 0])))}


def catalogue_dir() -> Path:
    from sonardesk.resources import path
    return path("cad")


def available_models(folder: Path | None = None) -> list[str]:
    """Models with feature points (a `NAME.features.json` beside `NAME.stl`)."""
    folder = folder or catalogue_dir()
    return sorted(p.name[: -len(".features.json")] for p in folder.glob("*.features.json"))


def load_model(name: str, folder: Path | None = None) -> ObjectModel:
    from ..sim.mesh import read_stl
    folder = folder or catalogue_dir()
    stl, feats = folder / f"{name}.stl", folder / f"{name}.features.json"
    if not stl.exists() or not feats.exists():
        raise NotFound(f"no object model {name!r} with feature points in {folder} "
                       f"(known: {', '.join(available_models(folder)) or 'none'})")
    try:
        pts = np.asarray(json.loads(feats.read_text())["features"], float).reshape(-1, 3)
    except (ValueError, KeyError) as e:
        raise InputError(f"{feats}: not a feature-point file ({type(e).__name__})") from None
    m = read_stl(stl)
    return ObjectModel(name, m.vertices, m.faces, pts)


def umeyama(A: np.ndarray, B: np.ndarray, w: np.ndarray, scale: bool) -> tuple[np.ndarray, np.ndarray, float]:
    """R, t, s minimising sum w |s R a + t - b|^2 (weighted Umeyama)."""
    w = w / w.sum()
    ma, mb = w @ A, w @ B
    A0, B0 = A - ma, B - mb
    C = (B0 * w[:, None]).T @ A0
    U, S, Vt = np.linalg.svd(C)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    R = U @ D @ Vt
    s = float(np.trace(np.diag(S) @ D) / (w @ np.sum(A0 ** 2, 1))) if scale else 1.0
    return R, mb - s * R @ ma, s


def fit_model(model: ObjectModel, landmarks: dict[int, np.ndarray], covariances: dict[int, np.ndarray] | None = None,
              mode: str = "rigid") -> ObjectFit:
    if mode not in ("rigid", "similarity"):
        raise InputError(f"fit mode {mode!r}: rigid or similarity")
    ids = sorted(landmarks)
    if len(ids) < 3:
        raise InputError(f"{len(ids)} landmark(s): a fit needs at least 3")
    K = len(model.features)
    use = ids if len(ids) <= K else sorted(ids, key=lambda j: np.trace(covariances[j]) if covariances else 0)[:K]
    B = np.array([landmarks[j] for j in use])
    w = np.array([1.0 / max(np.linalg.eigvalsh(covariances[j]).max(), 1e-8) for j in use]) if covariances else np.ones(len(use))
    fits = []
    for perm in itertools.permutations(range(K), len(use)):
        A = model.features[list(perm)]
        R, t, s = umeyama(A, B, w, mode == "similarity")
        res = float(np.sqrt(np.average(np.sum((A @ R.T * s + t - B) ** 2, 1), weights=w)))
        fits.append((res, R, t, s, perm))
    # flat targets fit as well upside down: among the fits as good as the best (within 5 % or 5 mm), take
    # the one standing on the seabed (the model's down axis along the world's down axis)
    low = min(f[0] for f in fits)
    near = [f for f in fits if f[0] <= max(low * 1.05, low + 0.005)]
    res, R, t, s, perm = max(near, key=lambda f: (round(f[1][2, 2], 3), -f[0]))
    return ObjectFit(model.name, R, t, s, dict(zip(use, perm)), res, mode)


def pose_error(fit: ObjectFit, model: ObjectModel, true_world_features: np.ndarray) -> dict:
    """Position (cm) and rotation (deg) error of the fitted pose against the truth (the rigid transform that
    puts the model's feature points on their true world positions)."""
    R0, t0, _ = umeyama(model.features, np.asarray(true_world_features, float), np.ones(len(model.features)), False)
    c = model.features.mean(0)
    dpos = float(np.linalg.norm((fit.scale * fit.R @ c + fit.t) - (R0 @ c + t0)))
    dR = fit.R @ R0.T
    ang = float(np.degrees(np.arccos(np.clip((np.trace(dR) - 1) / 2, -1, 1))))
    return {"position_cm": round(100 * dpos, 2), "rotation_deg": round(ang, 2), "scale": round(fit.scale, 4)}
