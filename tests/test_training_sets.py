"""Training sets out and back in: COCO (checked with pycocotools), ARACATI-layout CSVs, the CLI."""

import json
import shutil
import subprocess
import sys

import cv2
import numpy as np
import pytest
from pycocotools.coco import COCO

from test_operator_work import _blocks

from sonardesk.core.io.aracati import read_aracati
from sonardesk.core.io.training_import import import_training_set
from sonardesk.core.io.training_sets import export_aracati_csv, export_coco
from sonardesk.core.session import EditClass, LabelSegments, LabelSource, Session


@pytest.fixture
def labelled(pool_x_copy, tmp_path):
    """Frames 10 and 11 with three segments each: five operator labels, one unconfirmed propagation."""
    pristine = tmp_path / "pristine.sonardesk"
    with Session.open(pool_x_copy) as s:
        a, b = _blocks(s, 10), _blocks(s, 11)
        fish, pole = s.class_by_name("fish"), s.class_by_name("pole")
        s.commands.push(EditClass(pole.id, color="#102030"))
        for g, c in zip(a + b[:2], (fish, pole, fish, pole, pole)):
            s.commands.push(LabelSegments([g.id], c.id))
        s.commands.push(LabelSegments([b[2].id], fish.id, source=LabelSource.PROPAGATED))
    shutil.copy(pool_x_copy, pristine)
    with Session.open(pristine) as s:                   # the same dive without any labels, to import into
        for sid in list(s.segment_labels()):
            s.commands.push(LabelSegments([sid], None))
    return pool_x_copy, pristine


def _labels_by_place(s):
    """{(frame, first pixel): (class name, source)}."""
    from sonardesk.core.segments.pipeline import frame_segments
    names = {c.id: c.name for c in s.classes()}
    out = {}
    for f in (10, 11):
        labels = s.segment_labels(f)
        for g in frame_segments(s, f):
            if g.id in labels:
                b, m = g.pixels()
                out[(f, int(b[0]), int(m[0]), int(b.size))] = (names[labels[g.id][0]], labels[g.id][1])
    return out


def test_coco_export_reads_in_pycocotools_and_imports_back(labelled, tmp_path):
    src, pristine = labelled
    with Session.open(src) as s:
        r = export_coco(s, tmp_path / "coco")
        want = {k: v[0] for k, v in _labels_by_place(s).items() if v[1].is_training}
    assert r["images"] == 2 and r["annotations"] == 5          # the unconfirmed one is not training data
    coco = COCO(str(tmp_path / "coco" / "annotations.json"))
    assert {c["name"] for c in coco.loadCats(coco.getCatIds())} >= {"fish", "pole"}
    for ann in coco.loadAnns(coco.getAnnIds()):
        m = coco.annToMask(ann)
        img = coco.loadImgs(ann["image_id"])[0]
        assert m.shape == (img["height"], img["width"]) and m.sum() == ann["area"] > 0
        x, y, w, h = ann["bbox"]
        assert m[y:y + h, x:x + w].sum() == m.sum()
    img = coco.loadImgs(coco.getImgIds())[0]
    meta = img["sonardesk"]
    assert meta["frame_idx"] in (10, 11) and len(meta["bearings_rad"]) == meta["n_beams"] and meta["range_m"][1] > 0
    fan = cv2.imread(str(tmp_path / "coco" / img["file_name"]), cv2.IMREAD_UNCHANGED)
    assert fan.shape == (img["height"], img["width"])
    cls = cv2.imread(str(tmp_path / "coco" / "polar_masks" / f"frame_{meta['frame_idx']:06d}_class.png"),
                     cv2.IMREAD_UNCHANGED)
    assert cls.dtype == np.uint16 and cls.shape == (meta["n_bins"], meta["n_beams"]) and cls.max() > 0
    with Session.open(pristine) as s:
        r = import_training_set(s, tmp_path / "coco")
        got = _labels_by_place(s)
        assert r["labels"] == 5 and not r["skipped_frames"]
        assert {k: v[0] for k, v in got.items()} == want
        assert {v[1] for v in got.values()} == {LabelSource.IMPORTED}
        assert s.class_by_name("pole").color == "#102030"      # colours travel with the classes
        again = import_training_set(s, tmp_path / "coco")     # operator work is never overwritten
        assert again["labels"] == 0 and len(again["skipped_frames"]) == 2


def test_aracati_csv_export_is_read_by_the_aracati_reader_and_imports_back(labelled, tmp_path):
    src, pristine = labelled
    with Session.open(src) as s:
        r = export_aracati_csv(s, tmp_path / "csv", prefix="dive")
        want = {k: v[0] for k, v in _labels_by_place(s).items() if v[1].is_training}
    assert r["frames"] == 2 and r["labelled_segments"] == 5
    data = read_aracati(tmp_path / "csv", "dive")             # the published files' reader takes ours
    assert len(data.frame) == 6 and (data.label > 0).sum() == 5
    assert set(data.class_names()[data.label > 0]) == {"fish", "pole"}   # the paper's codes 5 and 1
    assert np.all(data.column("pixel_count") == 36)
    with Session.open(pristine) as s:
        r = import_training_set(s, tmp_path / "csv")
        assert r["labels"] == 5 and r["unmatched"] == 0
        assert {k: v[0] for k, v in _labels_by_place(s).items()} == want


def test_labels_cli(labelled, tmp_path):
    src, pristine = labelled

    def run(*a):
        return subprocess.run([sys.executable, "-m", "sonardesk.app", *a], capture_output=True, text=True)
    r = run("labels", "export", str(src), "--format", "coco", "--out", str(tmp_path / "c"))
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["annotations"] == 5
    r = run("labels", "import", str(pristine), str(tmp_path / "c"))
    assert r.returncode == 0 and json.loads(r.stdout)["labels"] == 5
    r = run("labels", "import", str(pristine), str(tmp_path / "nothing-here"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "nothing-here" in r.stderr
    (tmp_path / "bad.json").write_text("{not json")
    r = run("labels", "import", str(pristine), str(tmp_path / "bad.json"))
    assert r.returncode == 2 and "not a COCO annotation file" in r.stderr
