"""Messages off the wire into pings and poses, one at a time, with the importer's validation: a
malformed or truncated message is counted with its reason and skipped, never raised to the transport.
Transport-neutral: the Zenoh link and the bag follower both feed it (topic, type, CDR bytes)."""

from __future__ import annotations

from collections import Counter, deque
from dataclasses import dataclass, field

import numpy as np

from ..io.errors import FrameSkip
from ..io.fan_images import FanResampler, detect_fan, fan_image_spec
from ..io.ros_decode import _stamp_ns, decode_image, pose_from_msg, projected_to_frame, spec_from_projected
from ..io.ros_types import PSI, normalize_msgtype, typestore
from ..sonar.frame import PolarFrame, SonarSpec

SONAR_TYPES = (PSI, "sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
NAV_TYPES = ("nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/PoseWithCovarianceStamped")


@dataclass
class NavSample:
    t_ns: int
    xyz: np.ndarray
    rpy: np.ndarray
    cov: np.ndarray | None


@dataclass
class DecodeReport:
    """What was skipped and why (reasons counted; the latest few kept whole for the link panel)."""
    skipped: Counter = field(default_factory=Counter)
    recent: deque = field(default_factory=lambda: deque(maxlen=20))
    warnings: list[str] = field(default_factory=list)

    def skip(self, where: str, reason: str) -> None:
        self.skipped[reason] += 1
        self.recent.append(f"{where}: {reason}")

    @property
    def total(self) -> int:
        return sum(self.skipped.values())


class StreamDecoder:
    def __init__(self, base_spec: SonarSpec | None = None, n_beams: int = 128):
        self.ts = typestore(True)
        self.base = base_spec or SonarSpec(model="live", kind="fls")
        self.spec: SonarSpec | None = None          # from the first valid ping
        self.report = DecodeReport()
        self.n_beams = n_beams
        self._resampler: FanResampler | None = None
        self._beam_count: int | None = None

    def _message(self, where: str, msgtype: str, raw: bytes, kinds: tuple, what: str):
        """The deserialized message, or None with the reason counted (wrong kind, truncated, not this type)."""
        if msgtype not in kinds:
            self.report.skip(where, f"type {msgtype} is not {what}")
            return None
        try:
            return self.ts.deserialize_cdr(raw, msgtype)
        except Exception as e:                   # truncated or not this type: rosbags raises several kinds
            self.report.skip(where, f"cannot decode as {msgtype.rsplit('/', 1)[-1]} ({type(e).__name__})")
            return None

    def ping(self, topic: str, msgtype: str, raw: bytes, k: int) -> PolarFrame | None:
        where = f"{topic} message {k}"
        msgtype = normalize_msgtype(msgtype)
        msg = self._message(where, msgtype, raw, SONAR_TYPES, "a sonar image")
        if msg is None:
            return None
        try:
            if msgtype == PSI:
                f = projected_to_frame(msg, where, self.spec or self.base)
                if self.spec is None:
                    self.spec = spec_from_projected(msg, f, self.base)
            else:
                img = decode_image(msg, msgtype, where)
                if self._resampler is None or img.shape != self._resampler.shape:
                    fan = detect_fan(img, where)
                    self._resampler = FanResampler(fan, self.n_beams)
                    self._resampler.shape = img.shape
                r = self._resampler
                f = PolarFrame(r(img), r.bearings, r.ranges, _stamp_ns(msg.header), self.spec or self.base)
                if self.spec is None:
                    self.spec = fan_image_spec("live fan images", r.fan, self.n_beams, r.ranges)
        except FrameSkip as e:
            msg_ = str(e)
            self.report.skip(where, msg_[len(where) + 2:] if msg_.startswith(where + ": ") else msg_)
            return None
        except Exception as e:
            self.report.skip(where, f"cannot decode message ({type(e).__name__})")
            return None
        if self._beam_count is not None and f.n_beams != self._beam_count and len(self.report.warnings) < 100:
            self.report.warnings.append(f"{where}: beam count changed from {self._beam_count} to {f.n_beams} "
                                        f"(kept: each geometry is stored with its pings)")
        self._beam_count = f.n_beams
        return f

    def pose(self, topic: str, msgtype: str, raw: bytes, k: int) -> NavSample | None:
        where = f"{topic} message {k}"
        msgtype = normalize_msgtype(msgtype)
        msg = self._message(where, msgtype, raw, NAV_TYPES, "navigation")
        if msg is None:
            return None
        try:
            t, xyz, rpy, cov = pose_from_msg(msg, msgtype)
        except Exception as e:
            self.report.skip(where, f"cannot decode as {msgtype.rsplit('/', 1)[-1]} ({type(e).__name__})")
            return None
        if not (np.all(np.isfinite(xyz)) and np.all(np.isfinite(rpy))):
            self.report.skip(where, "pose contains NaN")
            return None
        if cov is not None and not np.any(cov):
            cov = None
        return NavSample(int(t), xyz, rpy, cov)
