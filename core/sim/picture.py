"""Where a dataset's fan pictures put the fan, so that simulated pictures are drawn the same way.

The watertank dataset's pictures (../shared/data/watertank-fls) are the ARIS fan resized to 480 x 320
without keeping its aspect: with the sonar's 30 degree field of view (the dataset's README), the
detected wedge's edges and far arc say a column covers 1.24 times the metres of a row (aspect 0.81;
fan_images.detect_fan and with_user_geometry). A simulated fan drawn with square pixels into the same
frame is 375 rows tall, and its speckle has 20 % fewer rows per range cell and more columns per beam:
the lag-1 correlations along rows and columns of a patch then differ from the real ones by geometry
alone, and they were what the patch-statistics discriminator read (held-out AUC 0.939 drawn square,
0.812 drawn in the pictures' layout, nothing else changed). So the realism measurement and its fits
draw simulated pings into the real pictures' own layout: apex, radii and aspect as the importer
detects them, with the sonar's known field of view and maximum range.

They also draw each beam as a wedge of one value (nearest beam; linear along range): at the far range,
where a beam is 2-3 columns wide, 18 % of the pairs of neighbours along a row are exactly equal, 99 % in
some columns at the fan's centre, against 3 % of neighbours down a column (a picture drawn bilinearly
in beams: 5 % against 3 %). Drawn bilinearly, simulated speckle is smoother across columns than any
grain allows: lag-1 along a row of the far range 0.68 against the real 0.53, with white speckle per
beam (nearest: 0.46, and the real value within reach of the fitted grain). `beams_drawn_as_wedges`
measures it on the pictures; tank.BEAMS says which drawing the realism measurement uses and why.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from ..io.fan_images import FanSpec, detect_fan, with_user_geometry
from ..sonar.geometry import _fractional_index


@dataclass(frozen=True, eq=False)
class PictureLayout:
    """A fan picture's pixel layout: its size and where the wedge lies in it (FanSpec, metres known)."""

    fan: FanSpec
    height: int
    width: int
    beam_wedges: bool = False       # each beam drawn as a wedge of one value (nearest beam), else bilinear
    _maps: dict = field(default_factory=dict, repr=False)

    @classmethod
    def of_pictures(cls, pictures: list[np.ndarray], fov_rad: float, max_range_m: float) -> "PictureLayout":
        """The layout of a set of pictures of one sonar: the wedge detected on their maximum (robust to
        dark frames), its aspect from the sonar's field of view, its scale from the maximum range, and
        how the pictures draw the beams (beams_drawn_as_wedges)."""
        stack = np.max(np.asarray(pictures), axis=0)
        fan = with_user_geometry(detect_fan(stack, "the real pictures"), float(np.degrees(fov_rad)), None)
        fan = replace(fan, metres_per_px=float(max_range_m) / fan.r_max_px, range_known=True)
        return cls(fan, int(stack.shape[0]), int(stack.shape[1]), beams_drawn_as_wedges(pictures, fan))

    def _lookup(self, bearings: np.ndarray, ranges: np.ndarray):
        key = (bearings.tobytes(), ranges.tobytes())
        if key not in self._maps:
            u, v = np.meshgrid(np.arange(self.width), np.arange(self.height))
            r, th = self.fan.pixel_to_polar(u, v)
            mb = _fractional_index(r.ravel(), ranges).reshape(r.shape)
            mm = _fractional_index(th.ravel(), bearings).reshape(r.shape)
            outside = np.isnan(mb) | np.isnan(mm)
            if self.beam_wedges:                 # the nearest beam; cv2.remap then interpolates range only
                mm = np.rint(mm)
            mb[outside], mm[outside] = -10.0, -10.0
            self._maps[key] = (mm.astype(np.float32), mb.astype(np.float32), ~outside)
        return self._maps[key]

    def valid_mask(self, bearings: np.ndarray, ranges: np.ndarray) -> np.ndarray:
        return self._lookup(np.asarray(bearings, np.float64), np.asarray(ranges, np.float64))[2]

    def remap(self, polar: np.ndarray, bearings: np.ndarray, ranges: np.ndarray) -> np.ndarray:
        """Polar intensities (bins x beams on these axes) -> the picture (float32, 0 outside the wedge),
        bilinear as FanGeometry.remap draws, or with beam_wedges the nearest beam, linear in range."""
        mm, mb, _ = self._lookup(np.asarray(bearings, np.float64), np.asarray(ranges, np.float64))
        return cv2.remap(np.asarray(polar, np.float32), mm, mb, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                         borderValue=0)


def beams_drawn_as_wedges(pictures: list[np.ndarray], fan: FanSpec, ratio: float = 3.0) -> bool:
    """Whether 8-bit fan pictures draw each beam as a wedge of one value: in the outer third of the
    range, where a beam spans more than one column, exactly equal neighbours along rows are then far more
    common (over `ratio` times) than down columns, which a bilinear drawing keeps about even."""
    P = np.asarray(pictures)
    if P.ndim != 3 or P.dtype != np.uint8:
        return False
    v, u = np.mgrid[0:P.shape[1], 0:P.shape[2]]
    r, _ = fan.pixel_to_polar(u, v)
    r_px = r / fan.metres_per_px
    far = (r_px > fan.r_min_px + 2 * (fan.r_max_px - fan.r_min_px) / 3) & (r_px < fan.r_max_px - 3)
    lit = P > 0
    along = far[:, 1:] & far[:, :-1] & lit[:, :, 1:] & lit[:, :, :-1]
    down = far[1:] & far[:-1] & lit[:, 1:] & lit[:, :-1]
    if along.sum() < 1000 or down.sum() < 1000:
        return False
    eq_along = float(((P[:, :, 1:] == P[:, :, :-1]) & along).sum() / along.sum())
    eq_down = float(((P[:, 1:] == P[:, :-1]) & down).sum() / down.sum())
    return eq_along > ratio * max(eq_down, 1e-3)
