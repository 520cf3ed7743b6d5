"""Folders of fan images (PNG/TIFF, 8 or 16 bit) with optional per-pixel class masks and box XML
(the layout of the marine-debris watertank data: images/, masks/, boxes/)."""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import cv2
import lz4.frame
import numpy as np

from ..sources import fan_file
from ..sonar.frame import PolarFrame, SonarSpec
from .errors import FrameSkip, ImportProblem, SkipReport
from .fan_images import ASSUMED_RANGE_WARNING, FanResampler, FanSpec, detect_fan, fan_image_spec, read_image, with_user_geometry
from .importer import Progress, new_session, tick

IMAGE_EXT = {".png", ".tif", ".tiff"}
WATERTANK_CLASSES = {0: "background", 1: "bottle", 2: "can", 3: "chain", 4: "drink-carton", 5: "hook", 6: "propeller",
                     7: "shampoo-bottle", 8: "standing-bottle", 9: "tire", 10: "valve", 11: "wall"}


def natural_key(p: Path):
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", p.name)]


def list_images(folder: Path) -> list[Path]:
    img_dir = folder / "images" if (folder / "images").is_dir() else folder
    return sorted((p for p in img_dir.iterdir() if p.suffix.lower() in IMAGE_EXT), key=natural_key)


def read_boxes(path: Path) -> list[dict]:
    """<object><name/><bndbox><x/><y/><w/><h/></bndbox></object> (COCO-style x, y, w, h in pixels)."""
    root = ET.parse(path).getroot()
    out = []
    for o in root.iter("object"):
        bb = o.find("bndbox")
        vals = {k: float(bb.findtext(k)) for k in ("x", "y", "w", "h")} if bb is not None else {}
        out.append({"name": o.findtext("name", ""), **vals})
    return out


class _FanCache:
    """Per-frame fan detection; frames of one range window share one geometry."""

    def __init__(self, fov, rng, n_beams):
        self.fov, self.rng, self.n_beams = fov, rng, n_beams
        self.known: list[tuple[FanSpec, FanResampler]] = []

    def get(self, img: np.ndarray, where: str) -> FanResampler:
        fan = with_user_geometry(detect_fan(img, where), self.fov, self.rng)
        for f, rs in self.known:
            if (abs(f.apex_v - fan.apex_v) < 4 and abs(f.apex_u - fan.apex_u) < 3 and abs(f.r_min_px - fan.r_min_px) < 4
                    and abs(f.r_max_px - fan.r_max_px) < 4 and abs(f.span - fan.span) < np.radians(0.6)):
                return rs
        rs = FanResampler(fan, self.n_beams)
        self.known.append((fan, rs))
        return rs


def import_folder(source, out, fan_fov_deg: float | None = None, fan_range_m: float | None = None,
                  n_beams: int = 128, frame_rate: float = 10.0, reference: bool = False, limit: int | None = None,
                  start: int = 0, progress: Progress | None = None) -> dict:
    source = Path(source)
    if not source.is_dir():
        raise ImportProblem(source, "not a folder of fan images")
    files = list_images(source)[start:]
    if limit:
        files = files[:limit]
    if not files:
        raise ImportProblem(source, "no PNG or TIFF images in this folder")
    mask_dir = source / "masks"
    box_dir = source / "boxes"
    report = SkipReport()
    fans = _FanCache(fan_fov_deg, fan_range_m, n_beams)
    n = 0
    t0 = 0
    vocabulary = None
    if mask_dir.is_dir():          # the data set's own classes become the session's (watertank: bottle, can, ...)
        from ..session.palette import CLASS_PALETTE
        vocabulary = [(n, CLASS_PALETTE[k % len(CLASS_PALETTE)], False)
                      for k, n in enumerate(n for i, n in sorted(WATERTANK_CLASSES.items()) if i)]
    with new_session(out, SonarSpec(model="fan images"), _mounting(), name=source.name, classes=vocabulary) as s:
        src_id = s.frames.add_source(fan_file.KIND, str(source.resolve()), {}) if reference else None
        spec_set = False
        for k, p in enumerate(files):
            try:
                img = read_image(p)
                rs = fans.get(img, str(p))
            except FrameSkip as e:
                report.add(p.name, str(e).split(": ", 1)[-1])
                continue
            polar = rs(img)
            f = PolarFrame(polar, rs.bearings, rs.ranges, t0 + int(k * 1e9 / frame_rate), s.spec)
            if not spec_set:
                fan = rs.fan
                spec = fan_image_spec("fan images", fan, n_beams, f.ranges, frame_rate)
                s.frames.set_sonar(spec, s.mounting)
                s.store.set_json("fan_geometry", fan.to_dict())
                spec_set = True
            gt_mask, objects = None, []
            mp = mask_dir / p.name
            if mp.exists():
                m = cv2.imread(str(mp), cv2.IMREAD_UNCHANGED)
                if m is not None and m.shape[:2] == img.shape[:2]:
                    gt_mask = rs(m if m.ndim == 2 else m[..., 0], nearest=True).astype(np.int16)
                else:
                    report.add(mp.name, "mask unreadable or of another size than its image")
            bp = box_dir / (p.stem + ".xml")
            if bp.exists():
                try:
                    objects = read_boxes(bp)
                except ET.ParseError:
                    report.add(bp.name, "box XML is not well formed")
            kw = {"source_id": src_id, "refs": [fan_file.reference(p, rs.fan, n_beams, f.n_bins)]} if reference else {}
            s.append_frames([f], **kw)
            if gt_mask is not None or objects:
                s.add_ground_truth([(len(s) - 1, json.dumps({"file": p.name}), None, "[]", json.dumps(objects),
                                     None if gt_mask is None else lz4.frame.compress(gt_mask.tobytes()))])
            n += 1
            if n % 20 == 0 or k == len(files) - 1:
                tick(progress, k + 1, len(files))
        if n == 0:
            raise ImportProblem(source, f"no usable fan images ({'; '.join(report.examples[:3])})")
        if not fan_range_m:
            report.warn(ASSUMED_RANGE_WARNING)
        s.store.set_json("class_map", WATERTANK_CLASSES if mask_dir.is_dir() else {})
        s.store.set_json("import", {"source": str(source), "skipped": report.to_dict(), "reference": reference,
                                    "warnings": report.warnings, "range_assumed": not fan_range_m,
                                    "clock": False})     # independent shots: times are made up from the frame rate
    return {"frames": n, "reference_in_place": reference, "geometries": len(fans.known),
            "range_assumed": not fan_range_m, **report.to_dict()}


def _mounting():
    from ..sonar.frame import Mounting
    return Mounting()
