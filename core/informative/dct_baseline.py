"""The DCT baseline (Eq. 4-6): orthonormal 2-D DCT-II coefficients of the frame, the low-frequency block as
the feature vector, an RBF SVM on top (probabilities from calibration)."""

from __future__ import annotations

import numpy as np
from scipy.fft import dctn
from sklearn.calibration import CalibratedClassifierCV
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC


def dct_features(x: np.ndarray, k: int = 12) -> np.ndarray:
    """x: (N, 1, H, W) prepared inputs -> (N, k*k) |B_pq| for p, q < k (alpha_p, alpha_q as in Eq. 5-6)."""
    B = dctn(x[:, 0], type=2, axes=(1, 2), norm="ortho")
    return np.log1p(np.abs(B[:, :k, :k])).reshape(len(x), -1)


class DCTClassifier:
    def __init__(self, k: int = 12, C: float = 3.0):
        self.k = k
        self.model = make_pipeline(StandardScaler(), CalibratedClassifierCV(SVC(C=C, class_weight="balanced"), cv=3))

    def fit(self, x: np.ndarray, y: np.ndarray) -> "DCTClassifier":
        self.model.fit(dct_features(x, self.k), y.astype(int))
        return self

    def predict_proba(self, x: np.ndarray) -> np.ndarray:
        return self.model.predict_proba(dct_features(x, self.k))[:, 1]
