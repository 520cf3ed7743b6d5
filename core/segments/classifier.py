"""Segment classification (section 3.4): an RBF SVM on min/max-normalised features (Table 3), gamma and C
chosen by k-fold cross-validation with a coarse log grid refined around its best cell (instead of the
paper's 6,000 x 6,000 linear grid), optional class weighting and a log transform for the heavy-tailed
features.

A trained model is stored as data (JSON): parameters, feature set, transform, scaler ranges, and the
training features and labels with their hash. Loading re-fits the SVM on that data (deterministic) and
checks the hash, so a model file can never run code when opened (no pickle).
"""

from __future__ import annotations

from ..errors import InputError, NotFound

import hashlib
import json
from dataclasses import asdict, dataclass, field
from typing import Callable

import numpy as np
from sklearn.calibration import CalibratedClassifierCV
from sklearn.model_selection import GridSearchCV, StratifiedKFold
from sklearn.preprocessing import MinMaxScaler
from sklearn.svm import SVC

from .features import FEATURE_SETS, HEAVY_TAILED

FORMAT = "sonardesk-segment-svm/1"


@dataclass(frozen=True)
class ClassifierConfig:
    features: tuple[str, ...] = tuple(FEATURE_SETS["10d"])
    log_heavy_tails: bool = False      # log1p of area, perimeter, ... before scaling
    class_weight: str | None = None    # None (the paper) or "balanced"
    k: int = 10                        # folds of the parameter search
    scoring: str = "accuracy"          # or "balanced_accuracy"
    coarse_gamma: tuple[float, ...] = tuple(np.logspace(-3, 3, 9))
    coarse_c: tuple[float, ...] = tuple(np.logspace(-1, 5, 9))
    refine_steps: int = 5              # per axis, over one coarse cell either side

    @classmethod
    def named(cls, name: str, k: int = 10) -> "ClassifierConfig":
        """'2d' and '10d' as in the paper; 'best' our improved configuration."""
        if name == "2d":
            return cls(features=tuple(FEATURE_SETS["2d"]), k=k)
        if name == "10d":
            return cls(features=tuple(FEATURE_SETS["10d"]), k=k)
        if name == "best":
            return cls(features=tuple(FEATURE_SETS["best"]), log_heavy_tails=True, class_weight="balanced", k=k,
                       scoring="accuracy")
        raise NotFound(f"unknown feature set {name!r} (2d, 10d, best)")


def _transform(X: np.ndarray, names: tuple[str, ...], log: bool) -> np.ndarray:
    X = np.asarray(X, dtype=np.float64).copy()
    if log:
        for j, n in enumerate(names):
            if n in HEAVY_TAILED:
                X[:, j] = np.log1p(np.maximum(X[:, j], 0))
            elif n.startswith("hu"):
                X[:, j] = np.sign(X[:, j]) * np.log1p(np.abs(X[:, j]) * 1e6)
    return X


def data_hash(X: np.ndarray, y: np.ndarray) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(X, np.float64).tobytes())
    h.update("\x00".join(map(str, y)).encode())
    return h.hexdigest()


@dataclass
class SegmentClassifier:
    config: ClassifierConfig
    gamma: float = 1.0
    C: float = 1.0
    classes: list[str] = field(default_factory=list)
    cv_score: float | None = None
    _svm: SVC | None = None
    _scaler: MinMaxScaler | None = None
    _X: np.ndarray | None = None
    _y: np.ndarray | None = None

    # --- training -------------------------------------------------------------------------
    @classmethod
    def train(cls, X: np.ndarray, y, config: ClassifierConfig, search: bool = True, gamma: float | None = None,
              C: float | None = None, progress: Callable[[int, int], bool | None] | None = None,
              seed: int = 0) -> "SegmentClassifier":
        y = np.asarray(y).astype(str)
        m = cls(config)
        Xt = _transform(X, config.features, config.log_heavy_tails)
        scaler = MinMaxScaler().fit(Xt)
        Xs = scaler.transform(Xt)
        if search:
            m.gamma, m.C, m.cv_score = m._search(Xs, y, progress, seed)
        else:
            m.gamma, m.C = float(gamma), float(C)
        m._fit(np.asarray(X, float), y, scaler)
        return m

    def _search(self, Xs, y, progress, seed):
        cfg = self.config
        k = max(2, min(cfg.k, int(np.min(np.unique(y, return_counts=True)[1]))))
        cv = StratifiedKFold(n_splits=k, shuffle=True, random_state=seed)
        base = SVC(kernel="rbf", class_weight=cfg.class_weight)
        g1 = GridSearchCV(base, {"gamma": list(cfg.coarse_gamma), "C": list(cfg.coarse_c)}, cv=cv, scoring=cfg.scoring,
                          n_jobs=1).fit(Xs, y)
        if progress is not None and progress(1, 2) is False:
            from .errors import TrainingCancelled
            raise TrainingCancelled("training cancelled")
        gb, cb = g1.best_params_["gamma"], g1.best_params_["C"]
        sg = np.log10(cfg.coarse_gamma[1] / cfg.coarse_gamma[0])
        sc = np.log10(cfg.coarse_c[1] / cfg.coarse_c[0])
        grid = {"gamma": list(gb * np.logspace(-sg, sg, cfg.refine_steps)), "C": list(cb * np.logspace(-sc, sc, cfg.refine_steps))}
        g2 = GridSearchCV(base, grid, cv=cv, scoring=cfg.scoring, n_jobs=1).fit(Xs, y)
        if progress is not None:
            progress(2, 2)
        return float(g2.best_params_["gamma"]), float(g2.best_params_["C"]), float(g2.best_score_)

    def _fit(self, X, y, scaler=None) -> None:
        cfg = self.config
        Xt = _transform(X, cfg.features, cfg.log_heavy_tails)
        self._scaler = scaler or MinMaxScaler().fit(Xt)
        Xs = self._scaler.transform(Xt)
        svm = SVC(kernel="rbf", gamma=self.gamma, C=self.C, class_weight=cfg.class_weight)
        self._svm = svm.fit(Xs, y)
        n_min = int(np.min(np.unique(y, return_counts=True)[1]))
        # confidences: the same SVM calibrated on held-out folds (sigmoid, one model)
        self._cal = CalibratedClassifierCV(SVC(kernel="rbf", gamma=self.gamma, C=self.C, class_weight=cfg.class_weight),
                                           ensemble=False, cv=max(2, min(3, n_min))).fit(Xs, y) if n_min >= 2 else None
        self.classes = [str(c) for c in self._svm.classes_]
        self._X, self._y = X, y

    # --- use --------------------------------------------------------------------------------
    def _prep(self, X) -> np.ndarray:
        Xt = _transform(np.atleast_2d(X), self.config.features, self.config.log_heavy_tails)
        return self._scaler.transform(Xt)

    def predict(self, X) -> np.ndarray:
        return self._svm.predict(self._prep(X))

    def predict_proba(self, X) -> np.ndarray:
        return self._proba(self._prep(X))

    def _proba(self, Xs: np.ndarray) -> np.ndarray:
        if self._cal is None:
            P = np.zeros((len(Xs), len(self.classes)))
            P[np.arange(len(Xs)), np.searchsorted(self.classes, self._svm.predict(Xs))] = 1.0
            return P
        return self._cal.predict_proba(Xs)

    def predict_with_confidence(self, X) -> tuple[np.ndarray, np.ndarray]:
        """The SVM's class and the calibrated probability of that class."""
        Xs = self._prep(X)
        pred = self._svm.predict(Xs)
        P = self._proba(Xs)
        idx = np.searchsorted(self.classes, pred)
        return pred, P[np.arange(len(pred)), idx]

    @property
    def scaler_ranges(self) -> dict[str, tuple[float, float]]:
        return {n: (float(a), float(b)) for n, a, b in zip(self.config.features, self._scaler.data_min_, self._scaler.data_max_)}

    # --- storage: data, never code ------------------------------------------------------------
    def to_json(self) -> str:
        return json.dumps({"format": FORMAT, "config": asdict(self.config), "gamma": self.gamma, "C": self.C,
                           "cv_score": self.cv_score, "classes": self.classes, "scaler": self.scaler_ranges,
                           "train_X": self._X.tolist(), "train_y": [str(v) for v in self._y],
                           "data_hash": data_hash(self._X, self._y)})

    @classmethod
    def from_json(cls, text: str, where: str = "model") -> "SegmentClassifier":
        try:
            d = json.loads(text)
        except json.JSONDecodeError as e:
            raise InputError(f"{where}: not a SonarDesk model file ({e.msg})") from None
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            raise InputError(f"{where}: not a SonarDesk segment model (format {d.get('format') if isinstance(d, dict) else '?'})")
        cfg = d["config"]
        cfg = ClassifierConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in cfg.items()})
        X = np.asarray(d["train_X"], float)
        y = np.asarray(d["train_y"]).astype(str)
        if data_hash(X, y) != d["data_hash"]:
            raise InputError(f"{where}: training data does not match its hash (file damaged or edited)")
        m = cls(cfg, float(d["gamma"]), float(d["C"]), cv_score=d.get("cv_score"))
        m._fit(X, y)
        return m

    def save(self, path) -> None:
        with open(path, "w") as f:
            f.write(self.to_json())

    @classmethod
    def load(cls, path) -> "SegmentClassifier":
        data = open(path, "rb").read()
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError:
            raise InputError(f"{path}: not a SonarDesk model file (binary data)") from None
        return cls.from_json(text, str(path))
