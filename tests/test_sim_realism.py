"""The realism measurement (core/sim/realism.py): it must tell real from real apart no better than chance,
see the simulator's present differences, and run from the CLI."""

import json

import numpy as np
import pytest

from conftest import DATA
from sonardesk.core.sim.realism import compare, read_real_fans, sample_patches

WT = DATA / "watertank-fls"


@pytest.fixture(scope="module")
def real():
    if not WT.exists():
        pytest.skip("shared watertank data not present")
    return read_real_fans(WT, 16)


def test_real_against_real_is_chance_and_statistics_agree(real):
    r = compare(real[0::2], real[1::2], per_frame=16, cnn_epochs=3)
    assert 0.3 <= r["auc_patch_statistics"] <= 0.75 and 0.3 <= r["auc_cnn"] <= 0.8, r
    assert r["statistics"]["speckle_range_px"]["relative_difference"] == pytest.approx(0, abs=0.2)
    assert r["floor_histogram_ks"] < 0.2


def test_patches_lie_inside_the_fan(real):
    P, g = sample_patches(real[:3], 10, np.random.default_rng(0))
    assert P.shape[1:] == (32, 32) and len(P) == len(g) == 30
    assert (P > 0).mean() > 0.99                     # the fan's outside is 0 in these pictures


def test_cli_measures_the_simulator(real, capsys):
    from sonardesk.app.cli import main
    assert main(["simulate", "realism", "--real", str(WT), "--frames", "6"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["frames"] == {"real": 6, "simulated": 6}
    assert r["auc_patch_statistics"] > 0.9           # today the simulator is easy to tell apart (issue 16)
    assert set(r["statistics"]) == {"floor_mean", "speckle_range_px", "speckle_bearing_px", "object_floor_contrast", "banding"}
