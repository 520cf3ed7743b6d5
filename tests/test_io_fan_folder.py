"""Fan-image folders: the real ARIS watertank frames (fan geometry, mask alignment), bad files, fuzzing."""

import shutil

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from conftest import DATA
from sonardesk.core.io import ImportProblem, import_folder, import_source
from sonardesk.core.io.errors import FrameSkip
from sonardesk.core.io.fan_images import FanResampler, detect_fan
from sonardesk.core.session import Session
from sonardesk.core.session.ground_truth import GroundTruth

WATERTANK = DATA / "watertank-fls"
needs_data = pytest.mark.skipif(not WATERTANK.exists(), reason="shared watertank data not present")


@pytest.fixture(scope="module")
def watertank_slice(tmp_path_factory):
    """30 real frames (with masks and boxes) copied into a folder of the same layout."""
    d = tmp_path_factory.mktemp("wt")
    for sub in ("images", "masks", "boxes"):
        (d / sub).mkdir()
    for i in range(0, 300, 10):
        n = f"marine-debris-aris3k-{i}"
        shutil.copy(WATERTANK / "images" / f"{n}.png", d / "images")
        shutil.copy(WATERTANK / "masks" / f"{n}.png", d / "masks")
        shutil.copy(WATERTANK / "boxes" / f"{n}.xml", d / "boxes")
    return d


@needs_data
def test_detected_fan_matches_the_aris_3000_span():
    spans = []
    for i in range(0, 600, 25):
        img = cv2.imread(str(WATERTANK / "images" / f"marine-debris-aris3k-{i}.png"), cv2.IMREAD_UNCHANGED)
        f = detect_fan(img)
        spans.append(np.degrees(f.span))
        assert img.shape == (480, 320) and f.apex_u == pytest.approx(160, abs=3)
        assert f.apex_v > 480          # the window starts beyond the apex: the apex lies below the image
    assert np.median(spans) == pytest.approx(30.0, abs=1.0)    # ARIS Explorer 3000: 30 deg
    assert np.std(spans) < 0.6


@needs_data
def test_import_watertank_slice_with_masks(watertank_slice, tmp_path):
    out = tmp_path / "wt.sonardesk"
    rep = import_folder(watertank_slice, out, fan_range_m=None)
    assert rep["frames"] == 30 and rep["skipped"] == 0
    with Session.open(out) as s:
        gt = GroundTruth(s)
        agree = []
        for k in (0, 7, 19):
            f = s.frames[k]
            assert f.n_beams == 128 and f.intensity.dtype == np.uint8
            g = gt.frame(k)
            assert g["mask"].shape == f.intensity.shape and len(g["objects"]) >= 1
            assert {"name", "x", "y", "w", "h"} <= set(g["objects"][0])
            # masks align after polar resampling: each labelled fan pixel finds its class at its (r, theta)
            name = g["pose"]["file"]
            mask = cv2.imread(str(watertank_slice / "masks" / name), cv2.IMREAD_UNCHANGED)
            img = cv2.imread(str(watertank_slice / "images" / name), cv2.IMREAD_UNCHANGED)
            fan = detect_fan(img)
            vv, uu = np.nonzero((mask > 0) & (img > 0))
            r_px = np.hypot((uu + 0.5 - fan.apex_u) / fan.aspect, vv + 0.5 - fan.apex_v)
            th = np.arctan2((uu + 0.5 - fan.apex_u) / fan.aspect, fan.apex_v - vv - 0.5)
            bi = np.clip(np.searchsorted(f.ranges / fan.metres_per_px, r_px), 0, f.n_bins - 1)
            be = np.clip(np.searchsorted(f.bearings, th), 0, f.n_beams - 1)
            agree.append(np.mean(g["mask"][bi, be] == mask[vv, uu]))
            # and the intensities: the polar frame re-projected is the image
            assert np.corrcoef(f.intensity[bi, be].astype(float), img[vv, uu].astype(float))[0, 1] > 0.8
        assert np.mean(agree) > 0.85
        assert s.store.get_json("class_map")["9"] == "tire"


@needs_data
def test_reference_in_place_folder(watertank_slice, tmp_path):
    out = tmp_path / "ref.sonardesk"
    import_source(watertank_slice, out, reference=True, limit=5)
    with Session.open(out) as s:
        assert s.store.count("frames", "WHERE data IS NULL") == len(s) == 5
        assert s.frames[3].intensity.shape[1] == 128 and s.frames[3].intensity.max() > 0


def test_bad_fan_images(tmp_path):
    d = tmp_path / "imgs"
    d.mkdir()
    cv2.imwrite(str(d / "a0.png"), np.zeros((200, 200), np.uint8))          # no wedge
    (d / "a1.png").write_bytes(b"not a png")                                 # unreadable
    with pytest.raises(ImportProblem) as e:
        import_folder(d, tmp_path / "s.sonardesk")
    assert "no usable fan images" in str(e.value) and "no fan wedge" in str(e.value)
    assert not (tmp_path / "s.sonardesk").exists()
    # one good image among bad ones: kept, the rest reported
    b = np.linspace(-0.5, 0.5, 32)
    from sonardesk.core.sonar import FanGeometry
    g = FanGeometry.fit(b, np.linspace(1, 10, 100), width=300, height=300)
    cv2.imwrite(str(d / "a2.png"), g.remap(np.full((100, 32), 120, np.uint8)))
    rep = import_folder(d, tmp_path / "s.sonardesk", n_beams=32)
    assert rep["frames"] == 1 and rep["skipped"] == 2
    assert np.degrees(detect_fan(cv2.imread(str(d / "a2.png"), 0)).span) == pytest.approx(np.degrees(1.0 * 32 / 31), abs=1)


def test_sixteen_bit_tiff(tmp_path):
    from sonardesk.core.sonar import FanGeometry
    d = tmp_path / "t"
    d.mkdir()
    g = FanGeometry.fit(np.linspace(-0.6, 0.6, 40), np.linspace(0.5, 20, 150), width=256, height=256)
    polar = np.random.default_rng(0).integers(1000, 60000, (150, 40)).astype(np.uint16)
    cv2.imwrite(str(d / "f.tiff"), g.remap(polar))
    import_folder(d, tmp_path / "s.sonardesk", n_beams=40)
    with Session.open(tmp_path / "s.sonardesk") as s:
        assert s.frames[0].intensity.dtype == np.uint16 and s.frames[0].intensity.max() > 1000


@settings(max_examples=60, deadline=None)
@given(arrays(np.uint8, st.tuples(st.integers(1, 60), st.integers(1, 60)), elements=st.integers(0, 255)))
def test_fuzz_fan_detection(img):
    """Any image: a fan spec, or a clear 'no fan wedge' reason; never a crash."""
    try:
        f = detect_fan(img, "fuzz.png")
    except FrameSkip as e:
        assert "fuzz.png" in str(e) and "no fan wedge" in str(e)
    else:
        assert f.r_max_px >= f.r_min_px >= 0
        FanResampler(f, 8)(img)
