"""Training sets back into a session: the COCO export (polar masks read exactly) and ARACATI-layout
CSVs (labels matched to the session's segments by frame and position, checked by centroid).

Imported labels carry LabelSource.IMPORTED (training data). A frame whose segments already carry labels
keeps them: an import never overwrites operator work; such frames are counted as skipped. Classes
missing from the session are added with the file's colour and static/dynamic. One transaction: a
failed import leaves the session as it was."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import cv2
import numpy as np

from ..errors import InputError
from ..segments.features import describe_all
from ..segments.pipeline import ensure_frame_segments, store_segments
from ..segments.segmenter import Segment
from ..session.operator_commands import AddClass
from ..session.palette import next_class_color
from ..session.session import Session
from .aracati import LABELS, read_aracati
from .training_sets import fan_for


def _class_ids(session: Session, wanted: list[dict]) -> dict[str, int]:
    have = {c.name: c.id for c in session.classes()}
    for w in wanted:
        if w["name"] not in have:
            cmd = AddClass(w["name"], w.get("color") or next_class_color(c.color for c in session.classes()),
                           dynamic=bool(w.get("dynamic")))
            cmd.do(session)
            have[w["name"]] = cmd.class_id
    return have


def import_coco(session: Session, path: str | Path) -> dict:
    path = Path(path)
    ann_file = path / "annotations.json" if path.is_dir() else path
    try:
        coco = json.loads(ann_file.read_text())
        images, anns, cats = coco["images"], coco["annotations"], coco["categories"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise InputError(f"{ann_file}: not a COCO annotation file ({type(e).__name__})") from None
    root = ann_file.parent
    cat_name = {c["id"]: c["name"] for c in cats}
    by_image: dict[int, list[dict]] = {}
    for a in anns:
        by_image.setdefault(a["image_id"], []).append(a)
    done = {"format": "coco", "frames": 0, "labels": 0, "skipped_frames": []}
    with session.atomic():
        ids = _class_ids(session, [{"name": c["name"], "color": c.get("color"),
                                    "dynamic": c.get("supercategory") == "dynamic"} for c in cats])
        for im in images:
            meta = im.get("sonardesk") or {}
            fidx = meta.get("frame_idx")
            if fidx is None or not 0 <= fidx < len(session):
                done["skipped_frames"].append({"image": im.get("file_name"), "why": "no SonarDesk frame index"})
                continue
            stem = Path(im["file_name"]).stem
            inst_png = root / "polar_masks" / f"{stem}_instance.png"
            inst = cv2.imread(str(inst_png), cv2.IMREAD_UNCHANGED)
            f = session.frames[fidx]
            if inst is None or inst.shape != (f.n_bins, f.n_beams):
                done["skipped_frames"].append({"image": im["file_name"], "why": f"{inst_png.name} missing or of another size"})
                continue
            if any(src.is_training for _, src, _ in session.segment_labels(fidx).values()):
                done["skipped_frames"].append({"image": im["file_name"], "why": "frame already labelled"})
                continue
            frame_anns = sorted(by_image.get(im["id"], []), key=lambda a: a["id"])
            segs = []
            for k, a in enumerate(frame_anns, start=1):
                b, m = np.nonzero(inst == k)
                if b.size:
                    segs.append((Segment(b.astype(np.int32), m.astype(np.int32), (int(b[0]), int(m[0])), 0.0),
                                 a["category_id"]))
            session.clear_unconfirmed_labels(fidx)
            new_ids = store_segments(session, fidx, [g for g, _ in segs], describe_all(f, [g for g, _ in segs]))
            for sid, (_, cat) in zip(new_ids, segs):
                session.import_label(sid, ids[cat_name[cat]])
            done["frames"] += 1
            done["labels"] += len(new_ids)
    session.events.classes_changed.emit()
    session.events.segment_labels_changed.emit(-1)
    return done


def import_aracati_csv(session: Session, folder: str | Path, prefix: str = "SonarDesk", max_px: float = 3.0) -> dict:
    """Labels from `_svm.csv` onto the segments of the same frames (by position, checked by centroid
    within max_px fan pixels; else the nearest centroid within max_px)."""
    folder = Path(folder)
    data = read_aracati(folder, prefix)
    names = dict(LABELS)
    classes_file = folder / f"{prefix}_classes.csv"
    extra = []
    if classes_file.exists():
        with open(classes_file, newline="") as fh:
            for row in csv.DictReader(fh):
                names[int(row["code"])] = row["name"]
                extra.append({"name": row["name"], "color": row.get("color"), "dynamic": row.get("dynamic") == "1"})
    lab = data.labelled()
    done = {"format": "csv", "labels": 0, "unmatched": 0, "skipped_frames": []}
    with session.atomic():
        wanted = extra or [{"name": names[int(c)]} for c in sorted(set(lab.label.tolist())) if int(c) in names]
        ids = _class_ids(session, wanted)
        for fidx in sorted(set(lab.frame.tolist())):
            if not 0 <= fidx < len(session):
                done["skipped_frames"].append({"frame": int(fidx), "why": "not in this session"})
                continue
            if any(src.is_training for _, src, _ in session.segment_labels(fidx).values()):
                done["skipped_frames"].append({"frame": int(fidx), "why": "frame already labelled"})
                continue
            f = session.frames[fidx]
            geom = fan_for(f)
            segs = ensure_frame_segments(session, fidx)
            cu, cv = geom.polar_to_pixel([g.features["range"] for g in segs], [g.features["bearing"] for g in segs])
            rows = np.flatnonzero(lab.frame == fidx)
            for r in rows:
                k, x, y = int(lab.seg[r]), lab.column("x")[r], lab.column("y")[r]
                d = np.hypot(cu - x, cv - y) if segs else np.zeros(0)
                j = k if k < len(segs) and d[k] <= max_px else (int(np.argmin(d)) if d.size and d.min() <= max_px else None)
                if j is None or names.get(int(lab.label[r])) not in ids:
                    done["unmatched"] += 1
                    continue
                session.import_label(segs[j].id, ids[names[int(lab.label[r])]])
                done["labels"] += 1
    session.events.classes_changed.emit()
    session.events.segment_labels_changed.emit(-1)
    return done


def import_training_set(session: Session, path: str | Path, fmt: str | None = None, prefix: str | None = None) -> dict:
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file or folder")
    if fmt is None:
        fmt = "coco" if path.suffix == ".json" or (path / "annotations.json").exists() else "csv"
    if fmt == "coco":
        return import_coco(session, path)
    if prefix is None:
        gd = sorted(path.glob("*_gd.csv"))
        if not gd:
            raise InputError(f"{path}: no *_gd.csv (ARACATI layout) and no annotations.json (COCO)")
        prefix = gd[0].name[: -len("_gd.csv")]
    return import_aracati_csv(session, path, prefix)
