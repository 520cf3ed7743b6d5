"""Shared fixtures: small simulated sessions, a Qt-free Session, Qt settings in a temporary folder."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("QT_API", "pyside6")
os.environ.setdefault("PYQTGRAPH_QT_LIB", "PySide6")

REPO = Path(__file__).resolve().parent.parent
SHARED = REPO.parent / "shared"
DATA = SHARED / "data"
ARTIFACTS = REPO / "tests" / "_artifacts"


@pytest.fixture(autouse=True)
def _live_priority_default():
    """File > Live work priority sets a preference of the program: each test starts from the default."""
    from sonardesk.core.live.priority import set_live_priority
    set_live_priority(None)
    yield
    set_live_priority(None)


@pytest.fixture(scope="session")
def artifacts() -> Path:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    return ARTIFACTS


@pytest.fixture(scope="session")
def sim_pool_x(tmp_path_factory) -> Path:
    """A small simulated pool-x dive (40 frames of 64 beams x 128 bins), written once per test run."""
    from sonardesk.core.sim import simulate
    p = tmp_path_factory.mktemp("sim") / "pool-x.sonardesk"
    simulate("pool-x", p, seed=3, frames=40, beams=64, bins=128).close()
    return p


@pytest.fixture(scope="session")
def sim_oilfield_mini(tmp_path_factory) -> Path:
    """A small simulated profiling-multibeam field (one manifold, three legs, 909 pings), written once."""
    from sonardesk.core.sim import simulate
    p = tmp_path_factory.mktemp("sim") / "oilfield-mini.sonardesk"
    simulate("oilfield-mini", p, seed=0).close()
    return p


@pytest.fixture
def oilfield_mini_copy(sim_oilfield_mini, tmp_path) -> Path:
    dst = tmp_path / "field.sonardesk"
    shutil.copy(sim_oilfield_mini, dst)
    return dst


@pytest.fixture
def pool_x_copy(sim_pool_x, tmp_path) -> Path:
    """A private copy a test may modify."""
    dst = tmp_path / "copy.sonardesk"
    shutil.copy(sim_pool_x, dst)
    return dst


@pytest.fixture
def empty_session(tmp_path):
    from sonardesk.core.session import Session
    s = Session.create(tmp_path / "empty.sonardesk")
    yield s
    s.close()


def watertank_names(n: int, start: int = 0) -> list[str]:
    return [f"marine-debris-aris3k-{i}" for i in range(start, start + n)]


def watertank_slice(dst: Path, n: int, start: int = 0, step: int = 1) -> Path:
    """n real watertank frames (with masks and boxes) copied into dst in the dataset's layout."""
    src = DATA / "watertank-fls"
    if not src.exists():
        pytest.skip("shared watertank data not present")
    d = dst / "watertank"
    for sub in ("images", "masks", "boxes"):
        (d / sub).mkdir(parents=True, exist_ok=True)
    for i in range(start, start + n * step, step):
        name = f"marine-debris-aris3k-{i}"
        shutil.copy(src / "images" / f"{name}.png", d / "images")
        shutil.copy(src / "masks" / f"{name}.png", d / "masks")
        shutil.copy(src / "boxes" / f"{name}.xml", d / "boxes")
    return d


@pytest.fixture
def make_window(qtbot, tmp_path, monkeypatch):
    """A shown MainWindow on a session, with its settings and log in the test's folder."""
    monkeypatch.setenv("SONARDESK_LOG_DIR", str(tmp_path / "logs"))
    from PySide6 import QtCore

    from sonardesk.app.main_window import MainWindow
    from sonardesk.core.session import Session
    made = []

    def make(session_path, with_3d: bool = False):
        w = MainWindow(QtCore.QSettings(str(tmp_path / "s.ini"), QtCore.QSettings.IniFormat), with_3d=with_3d)
        qtbot.addWidget(w)
        w.show()
        qtbot.waitExposed(w)
        w.set_session(Session.open(session_path))
        made.append(w)
        return w
    yield make
    for w in made:
        w.close()


def tiny_cnn(classes=("tire", "bottle")):
    """A real segment CNN, the head alone on features (a second to train), for tests of what is stored
    and shown about a namer rather than of the network (tests/test_segment_cnn.py)."""
    from sonardesk.core.segments.cnn import CNNConfig, SegmentCNN
    rng = np.random.default_rng(0)
    cfg = CNNConfig(inputs="features", epochs=1, width=4, native=0, refit=False, members=1)
    X = np.abs(rng.normal(1.0, 0.3, (24, len(cfg.features)))) + 0.1
    y = np.array([classes[k % len(classes)] for k in range(24)])
    return SegmentCNN.train(np.zeros((24, 2, 1, 1), np.float32), np.zeros((24, 2)), X, y, cfg)


@pytest.fixture
def tank(tmp_path):
    """A session of 12 real watertank frames (40, 43, ..., 73) with their masks, imported as a user would."""
    from sonardesk.core.io import import_folder
    src = watertank_slice(tmp_path, 12, start=40, step=3)
    path = tmp_path / "wt.sonardesk"
    import_folder(src, path)
    return path
