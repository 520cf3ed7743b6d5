"""Vehicle navigation: timestamped poses in local NED with covariance, as a DVL/INS reports them."""

from __future__ import annotations

from ..errors import InputError

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from .rotation import matrix_to_rpy, rpy_to_matrix, slerp_rpy


@dataclass(frozen=True)
class Pose:
    """Vehicle pose: position (m, NED) and roll/pitch/yaw (rad); covariance 6x6 over (x,y,z,r,p,y)."""

    t_ns: int = 0
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    cov: np.ndarray | None = field(default=None, compare=False)

    def matrix(self) -> np.ndarray:
        """4x4 transform vehicle -> world."""
        T = np.eye(4)
        T[:3, :3] = rpy_to_matrix(*self.rpy)
        T[:3, 3] = self.xyz
        return T

    @classmethod
    def from_matrix(cls, T: np.ndarray, t_ns: int = 0) -> "Pose":
        return cls(int(t_ns), tuple(map(float, T[:3, 3])), tuple(map(float, matrix_to_rpy(T[:3, :3]))))


_IU = np.triu_indices(6)


def pack_covariances(cov) -> np.ndarray:
    """(N, 6, 6) covariances -> (N, 21) float32 upper triangles, symmetrised. A live track holds one per
    navigation sample (72,000 an hour at 20 Hz): 84 bytes a sample instead of 288, and float32's seven
    digits are far finer than any INS knows its own error."""
    c = np.asarray(cov, dtype=np.float64).reshape(-1, 6, 6)
    return (0.5 * (c + c.transpose(0, 2, 1)))[:, _IU[0], _IU[1]].astype(np.float32)


def unpack_covariances(packed: np.ndarray) -> np.ndarray:
    """(N, 21) upper triangles -> (N, 6, 6) float64 symmetric matrices."""
    out = np.zeros((len(packed), 6, 6))
    out[:, _IU[0], _IU[1]] = packed
    out[:, _IU[1], _IU[0]] = packed
    return out


class NavTrack:
    """A time-ordered series of poses; interpolates the pose at any frame time. Covariances are kept
    packed (see pack_covariances): `cov` unpacks them all, `cov_at` one."""

    def __init__(self, t_ns: np.ndarray, xyz: np.ndarray, rpy: np.ndarray, cov: np.ndarray | None = None):
        t_ns = np.asarray(t_ns, dtype=np.int64)
        order = np.argsort(t_ns, kind="stable")
        self.t_ns = t_ns[order]
        self.xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)[order]
        self.rpy = np.asarray(rpy, dtype=np.float64).reshape(-1, 3)[order]
        self._cov = None if cov is None else pack_covariances(cov)[order]
        if not (len(self.t_ns) == len(self.xyz) == len(self.rpy)):
            raise ValueError("navigation arrays differ in length")
        if self._cov is not None and len(self._cov) != len(self.t_ns):
            raise ValueError("navigation covariances differ in length from the poses")
        self._slerp = None

    @property
    def cov(self) -> np.ndarray | None:
        """All covariances, (N, 6, 6) float64, unpacked afresh on each call; None when not recorded."""
        return None if self._cov is None else unpack_covariances(self._cov)

    @property
    def has_cov(self) -> bool:
        return self._cov is not None

    def cov_at(self, i: int) -> np.ndarray | None:
        """The covariance of sample i, 6 x 6 float64, or None when the track has none."""
        return None if self._cov is None else unpack_covariances(self._cov[[i]])[0]

    def appended(self, t_ns: np.ndarray, xyz: np.ndarray, rpy: np.ndarray, cov: np.ndarray | None = None) -> "NavTrack":
        """This track with later samples added, in amortised O(k), not O(n): a live dive extends its track
        with every ping, and copying an hour of samples (6 x 6 covariances) each time costs milliseconds a
        ping. The new track shares storage grown by doubling; this one stays a valid view of its own
        samples. The samples must be in order and later than the last; cov as this track has it."""
        t_ns = np.asarray(t_ns, np.int64).ravel()
        k, n = t_ns.size, len(self)
        if k == 0:
            return self
        if (n and t_ns[0] <= self.t_ns[-1]) or np.any(np.diff(t_ns) <= 0):
            raise ValueError("appended navigation samples must be later than the track's and in order")
        if (cov is None) != (self._cov is None):
            raise ValueError("appended navigation samples must have covariances exactly when the track has")
        st = self.__dict__.get("_store")
        if st is None or st["n"] != n or st["t"].size < n + k:          # not the newest view, or full
            cap = max(2 * (n + k), 1024)
            st = {"n": n, "t": np.empty(cap, np.int64), "xyz": np.empty((cap, 3)), "rpy": np.empty((cap, 3)),
                  "cov": None if self._cov is None else np.empty((cap, 21), np.float32)}
            st["t"][:n], st["xyz"][:n], st["rpy"][:n] = self.t_ns, self.xyz, self.rpy
            if self._cov is not None:
                st["cov"][:n] = self._cov
        st["t"][n:n + k] = t_ns
        st["xyz"][n:n + k] = np.asarray(xyz, float).reshape(-1, 3)
        st["rpy"][n:n + k] = np.asarray(rpy, float).reshape(-1, 3)
        if cov is not None:
            st["cov"][n:n + k] = pack_covariances(cov)
        st["n"] = n + k
        out = object.__new__(NavTrack)
        out.t_ns, out.xyz, out.rpy = st["t"][:n + k], st["xyz"][:n + k], st["rpy"][:n + k]
        out._cov = None if st["cov"] is None else st["cov"][:n + k]
        out._slerp, out._store = None, st
        return out

    @classmethod
    def empty(cls) -> "NavTrack":
        return cls(np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3)))

    def __len__(self) -> int:
        return int(self.t_ns.size)

    @property
    def span_ns(self) -> tuple[int, int] | None:
        return (int(self.t_ns[0]), int(self.t_ns[-1])) if len(self) else None

    def _rotations(self) -> Slerp:
        if self._slerp is None:
            rot = Rotation.from_euler("ZYX", self.rpy[:, ::-1])
            self._slerp = Slerp(self.t_ns.astype(np.float64), rot)
        return self._slerp

    def interpolate(self, t_ns) -> tuple[np.ndarray, np.ndarray]:
        """Positions (N, 3) and rpy (N, 3) at the given times; clamped at the ends of the track."""
        if len(self) == 0:
            raise InputError("no navigation in this session")
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.float64))
        tc = np.clip(t, self.t_ns[0], self.t_ns[-1])
        tf = self.t_ns.astype(np.float64)
        xyz = np.stack([np.interp(tc, tf, self.xyz[:, k]) for k in range(3)], axis=-1)
        if len(self) == 1:
            return xyz, np.repeat(self.rpy, len(t), axis=0)
        if tc.size <= 4 and self._slerp is None and len(self) > 64:
            # a few times on a track that was just extended (a live dive): slerp the bracketing samples only,
            # instead of building the whole track's interpolator again for every new pose
            i = np.clip(np.searchsorted(tf, tc, side="right"), 1, len(self) - 1)
            span = tf[i] - tf[i - 1]
            frac = np.where(span > 0, (tc - tf[i - 1]) / np.where(span > 0, span, 1), 0.0)
            return xyz, slerp_rpy(self.rpy[i - 1], self.rpy[i], frac)
        rpy = self._rotations()(tc).as_euler("ZYX")[:, ::-1]
        return xyz, rpy

    def pose_at(self, t_ns: int) -> Pose:
        xyz, rpy = self.interpolate(t_ns)
        cov = None
        if self._cov is not None and len(self):
            cov = self.cov_at(int(np.clip(np.searchsorted(self.t_ns, t_ns), 0, len(self) - 1)))
        return Pose(int(t_ns), tuple(xyz[0]), tuple(rpy[0]), cov)

    def nearest_gap_ns(self, t_ns: int) -> int:
        """Time from t to the nearest navigation sample (to warn when a frame has no nav near it)."""
        if len(self) == 0:
            return np.iinfo(np.int64).max
        i = np.searchsorted(self.t_ns, t_ns)
        cand = [abs(int(self.t_ns[j]) - int(t_ns)) for j in (i - 1, i) if 0 <= j < len(self)]
        return min(cand)
