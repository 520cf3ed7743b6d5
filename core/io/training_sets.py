"""Training sets out (and back in) in the formats other tools read.

- COCO instance segmentation of the fan images (`annotations.json`, `images/*.png`), each image with
  its sonar metadata (range window, bearings, sound speed and frequency when known, whether the range
  is assumed), masks as uncompressed RLE (exact for thin segments, where polygons degenerate); beside
  it the polar masks as 16-bit PNG (`polar_masks/*_class.png`: class ids, `*_instance.png`: the COCO
  annotation order, 1-based), which are what an import reads back without any resampling loss.
- The segment feature table as the ARACATI 2014 `_gd.csv` / `_svm.csv` / `_wt.csv` files of the
  segmentation paper's tool (SonarClassifier), so that tool reads our segments; `_classes.csv` maps our
  label codes to class names (marina classes keep the paper's codes).

Only labels that are training data (LabelSource.is_training) are exported unless all are asked for.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import cv2
import numpy as np

from ..segments.pipeline import frame_segments
from ..session.provenance import LabelSource
from ..session.session import Session
from ..sonar.geometry import FanGeometry
from .aracati import GD_COLUMNS, LABELS

ARACATI_CODES = {v: k for k, v in LABELS.items()}


def fan_for(frame, max_pixels: int = 1_500_000) -> FanGeometry:
    """The fan image of a frame at about one pixel per bin along range."""
    return FanGeometry.fit(frame.bearings, frame.ranges, max_pixels=min(max_pixels, 4 * frame.n_bins * frame.n_beams))


def _labelled(session: Session, all_labels: bool) -> dict[int, dict[int, tuple[int, LabelSource]]]:
    """frame -> {segment id: (class id, source)}."""
    out: dict[int, dict[int, tuple[int, LabelSource]]] = {}
    by_frame = {}
    for sid, fidx, _ in session.all_segment_features():
        by_frame[sid] = fidx
    for sid, (cid, src, _) in session.segment_labels().items():
        if all_labels or src.is_training:
            out.setdefault(by_frame[sid], {})[sid] = (cid, src)
    return out


def _rle(mask: np.ndarray) -> dict:
    """COCO uncompressed RLE (column-major runs, starting with zeros)."""
    flat = np.asfortranarray(mask).reshape(-1, order="F").astype(np.uint8)
    change = np.flatnonzero(np.diff(np.concatenate([[0], flat, [1 - flat[-1] if flat.size else 0]])))
    counts = np.diff(np.concatenate([[0], change])).tolist()
    if flat.size and flat[0] == 1:
        counts = [0] + counts
    total = int(sum(counts))
    if total > mask.size:              # the closing sentinel run
        counts[-1] -= total - mask.size
        if counts[-1] == 0:
            counts.pop()
    return {"counts": [int(c) for c in counts], "size": [int(mask.shape[0]), int(mask.shape[1])]}


def _image_png(intensity: np.ndarray) -> np.ndarray:
    if intensity.dtype in (np.uint8, np.uint16):
        return intensity
    a = np.nan_to_num(intensity.astype(np.float64))
    hi = np.percentile(a, 99.9) or 1.0
    return np.clip(a / hi * 65535, 0, 65535).astype(np.uint16)


def _sonar_meta(session: Session, f, geom: FanGeometry) -> dict:
    sp, imp = session.spec, session.store.get_json("import", {}) or {}
    return {"frame_idx": int(f.index), "t_ns": int(f.t_ns), "session": session.name,
            "range_m": [float(f.ranges[0]), float(f.ranges[-1])], "n_bins": f.n_bins, "n_beams": f.n_beams,
            "bearings_rad": [float(b) for b in f.bearings], "sound_speed_mps": sp.sound_speed,
            "frequency_hz": sp.frequency_hz, "sonar": sp.model, "range_assumed": bool(imp.get("range_assumed", False)),
            "fan": {"resolution_m": geom.resolution, "y_min_m": geom.y_min, "x_max_m": geom.x_max},
            "dtype": str(f.intensity.dtype)}


def export_coco(session: Session, out: str | Path, all_labels: bool = False, progress=None) -> dict:
    out = Path(out)
    (out / "images").mkdir(parents=True, exist_ok=True)
    (out / "polar_masks").mkdir(exist_ok=True)
    classes = session.classes()
    cats = [{"id": c.id, "name": c.name, "supercategory": "dynamic" if c.dynamic else "static", "color": c.color}
            for c in classes]
    images, anns = [], []
    labelled = _labelled(session, all_labels)
    for k, (fidx, labels) in enumerate(sorted(labelled.items())):
        f = session.frames[fidx]
        geom = fan_for(f)
        name = f"frame_{fidx:06d}"
        cv2.imwrite(str(out / "images" / f"{name}.png"), geom.remap(_image_png(f.intensity)))
        cls_img = np.zeros((f.n_bins, f.n_beams), np.uint16)
        inst_img = np.zeros_like(cls_img)
        img_id = fidx + 1
        images.append({"id": img_id, "file_name": f"images/{name}.png", "width": geom.width, "height": geom.height,
                       "sonardesk": _sonar_meta(session, f, geom)})
        n_inst = 0
        for seg in frame_segments(session, fidx):
            if seg.id not in labels:
                continue
            cid, src = labels[seg.id]
            b, m = seg.pixels()
            n_inst += 1
            cls_img[b, m] = cid
            inst_img[b, m] = n_inst
            polar = np.zeros_like(cls_img, np.uint8)
            polar[b, m] = 1
            fan = geom.remap_labels(polar)
            if not fan.any():          # smaller than a fan pixel: mark its centre
                u, v = geom.polar_to_pixel(seg.features["range"], seg.features["bearing"])
                fan[int(np.clip(round(float(v)), 0, geom.height - 1)), int(np.clip(round(float(u)), 0, geom.width - 1))] = 1
            ys, xs = np.nonzero(fan)
            anns.append({"id": len(anns) + 1, "image_id": img_id, "category_id": cid, "iscrowd": 0,
                         "segmentation": _rle(fan), "area": int(fan.sum()),
                         "bbox": [int(xs.min()), int(ys.min()), int(np.ptp(xs) + 1), int(np.ptp(ys) + 1)],
                         "sonardesk": {"segment_id": seg.id, "source": src.value, "polar_bbox": list(seg.bbox)}})
        cv2.imwrite(str(out / "polar_masks" / f"{name}_class.png"), cls_img)
        cv2.imwrite(str(out / "polar_masks" / f"{name}_instance.png"), inst_img)
        if progress is not None and progress(k + 1, len(labelled)) is False:
            break
    coco = {"info": {"description": f"SonarDesk training set from {session.path.name}", "version": "1.0"},
            "licenses": [], "images": images, "annotations": anns, "categories": cats}
    (out / "annotations.json").write_text(json.dumps(coco))
    return {"format": "coco", "out": str(out), "images": len(images), "annotations": len(anns),
            "categories": len(cats)}


def _code_map(session: Session) -> dict[int, int]:
    """class id -> ARACATI label code (the paper's codes for its classes, 7, 8, ... for the others)."""
    out, nxt = {}, max(LABELS) + 1
    for c in session.classes():
        if c.name in ARACATI_CODES:
            out[c.id] = ARACATI_CODES[c.name]
        else:
            out[c.id], nxt = nxt, nxt + 1
    return out


def _gd_row(k: int, seg, f, geom: FanGeometry) -> list:
    d = seg.features
    u, v = geom.polar_to_pixel(d["range"], d["bearing"])
    b, m = seg.pixels()
    r, t = f.ranges[b], f.bearings[m]
    x, y = r * np.sin(t), r * np.cos(t)
    ang = 0.5 * np.degrees(np.arctan2(2 * np.cov(x, y)[0, 1], np.var(x) - np.var(y))) if b.size > 1 else 0.0
    vals = {"seg_id": k, "x": float(u), "y": float(v), "mean_intensity": d["mean_intensity"], "dx": d["width"],
            "dy": d["height"], "std_intensity": d["std_intensity"], "angle": float(ang),
            "pixel_count": d["pixel_count"], "perimeter": d["perimeter"], "area": d["area"], "hull_area": d["hull_area"],
            **{f"hu{i}": d.get(f"hu{i}", 0.0) for i in range(1, 8)}}
    return [vals[c] for c in GD_COLUMNS]


def export_aracati_csv(session: Session, out: str | Path, prefix: str = "SonarDesk", all_labels: bool = False) -> dict:
    """Every segmented frame (the paper's files hold unlabelled segments too, label -1)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    labels = {sid: v for fr in _labelled(session, all_labels).values() for sid, v in fr.items()}
    codes = _code_map(session)
    frames = sorted({fidx for _, fidx, _ in session.all_segment_features()})
    gd, svm, wt = [str(len(frames))], [str(len(frames))], [str(len(frames))]
    n_lab = 0
    for fidx in frames:
        f = session.frames[fidx]
        geom = fan_for(f)
        segs = frame_segments(session, fidx)
        gd.append(f"{fidx},{len(segs)},")
        svm.append(f"{fidx},{int(any(s.id in labels for s in segs))},{len(segs)},")
        wt.append(f"{fidx},images/frame_{fidx:06d}.png")
        for k, seg in enumerate(segs):
            gd.append(",".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in _gd_row(k, seg, f, geom)) + ",")
            lab = codes[labels[seg.id][0]] if seg.id in labels else -1
            n_lab += lab > 0
            svm.append(f"{k},{lab},{seg.id},")
    for kind, lines in (("gd", gd), ("svm", svm), ("wt", wt)):
        (out / f"{prefix}_{kind}.csv").write_text("\n".join(lines) + "\n")
    with open(out / f"{prefix}_classes.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["code", "name", "color", "dynamic"])
        for c in session.classes():
            w.writerow([codes[c.id], c.name, c.color, int(c.dynamic)])
    return {"format": "csv", "out": str(out), "frames": len(frames), "labelled_segments": int(n_lab)}
