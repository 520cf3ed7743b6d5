"""The recorded polar sonar frame and the description of the sonar that made it.

Conventions (see geometry.py): ranges in metres, bearings in radians positive to
starboard, time in int64 nanoseconds since the epoch. Intensities keep the dtype
the sonar recorded; algorithms convert when they need floats.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from ..errors import InputError
from .rotation import rpy_to_matrix

SUPPORTED_DTYPES = (np.uint8, np.uint16, np.float32)


class FrameError(InputError):
    """A frame whose arrays are inconsistent (shapes, monotonic axes, NaNs)."""


@dataclass(frozen=True)
class SonarSpec:
    """What the sonar is: the fixed properties a frame needs to be interpreted."""

    model: str = "generic"
    fov_h: float = math.radians(120.0)        # horizontal field of view, rad
    aperture_v: float = math.radians(20.0)    # vertical beam width (elevation aperture), rad
    frequency_hz: float = 720e3
    sound_speed: float = 1500.0               # m/s
    max_range: float = 30.0                   # m
    frame_rate: float = 20.0                  # Hz
    n_beams: int = 256
    n_bins: int = 500
    min_range: float = 0.0
    kind: str = "fls"                         # "fls" forward-looking imaging, "profiler" multibeam
    unknown: tuple[str, ...] = ()             # fields the source did not give (defaults filled in): shown as unknown

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "SonarSpec":
        known = {k: v for k, v in d.items() if k in cls.__dataclass_fields__}
        if "unknown" in known:
            known["unknown"] = tuple(known["unknown"])
        return cls(**known)

    def is_known(self, field_name: str) -> bool:
        return field_name not in self.unknown

    def bearings(self) -> np.ndarray:
        """Evenly spaced beam centres across the FOV (real sonars may differ; frames carry their own)."""
        half = self.fov_h / 2
        return np.linspace(-half, half, self.n_beams)

    def ranges(self) -> np.ndarray:
        """Bin centres from min_range to max_range."""
        dr = (self.max_range - self.min_range) / self.n_bins
        return self.min_range + dr * (np.arange(self.n_bins) + 0.5)


@dataclass(frozen=True)
class Mounting:
    """Where the sonar sits on the vehicle: offset (m, vehicle frame) and roll/pitch/yaw (rad).

    A forward-looking sonar tilted down 20 deg has pitch = -20 deg (nose down is negative pitch
    in the x-forward, z-down convention).
    """

    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def matrix(self) -> np.ndarray:
        """4x4 homogeneous transform from sonar frame to vehicle frame."""
        T = np.eye(4)
        T[:3, :3] = rpy_to_matrix(*self.rpy)
        T[:3, 3] = self.xyz
        return T

    def to_dict(self) -> dict:
        return {"xyz": list(self.xyz), "rpy": list(self.rpy)}

    @classmethod
    def from_dict(cls, d: dict) -> "Mounting":
        return cls(tuple(map(float, d.get("xyz", (0, 0, 0)))), tuple(map(float, d.get("rpy", (0, 0, 0)))))


@dataclass
class PolarFrame:
    """One ping as recorded: intensity[bin, beam] with its own range and bearing axes."""

    intensity: np.ndarray
    bearings: np.ndarray
    ranges: np.ndarray
    t_ns: int
    spec: SonarSpec = field(default_factory=SonarSpec)
    mounting: Mounting = field(default_factory=Mounting)
    index: int | None = None

    def __post_init__(self) -> None:
        self.bearings = np.asarray(self.bearings, dtype=np.float64)
        self.ranges = np.asarray(self.ranges, dtype=np.float64)
        self.t_ns = int(self.t_ns)

    @property
    def n_bins(self) -> int:
        return int(self.intensity.shape[0])

    @property
    def n_beams(self) -> int:
        return int(self.intensity.shape[1])

    @property
    def t_s(self) -> float:
        return self.t_ns * 1e-9

    def validate(self, where: str = "frame") -> "PolarFrame":
        """Raise FrameError with a one-line reason if the frame cannot be used."""
        a = self.intensity
        if a.ndim != 2:
            raise FrameError(f"{where}: intensity must be 2-D (bins x beams), got shape {a.shape}")
        if a.dtype.type not in SUPPORTED_DTYPES:
            raise FrameError(f"{where}: unsupported intensity dtype {a.dtype}")
        if self.bearings.shape != (a.shape[1],):
            raise FrameError(f"{where}: {self.bearings.size} bearings for {a.shape[1]} beams")
        if self.ranges.shape != (a.shape[0],):
            raise FrameError(f"{where}: {self.ranges.size} ranges for {a.shape[0]} bins")
        for name, ax in (("bearings", self.bearings), ("ranges", self.ranges)):
            if not np.all(np.isfinite(ax)):
                raise FrameError(f"{where}: {name} contain NaN or infinity")
            if ax.size > 1 and not np.all(np.diff(ax) > 0):
                raise FrameError(f"{where}: {name} are not strictly increasing")
        if self.ranges.size and self.ranges[0] < 0:
            raise FrameError(f"{where}: negative range {self.ranges[0]}")
        if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
            raise FrameError(f"{where}: intensity contains NaN or infinity")
        return self
