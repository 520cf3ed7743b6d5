"""The inference copies that make a frame fit one core give the trained networks' outputs."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from sonardesk.core.segments.cnn import CNNConfig, _net as segment_net  # noqa: E402
from sonardesk.core.segments.learned import _net as unet  # noqa: E402
from sonardesk.core.segments.torch_infer import inference_copy  # noqa: E402


def _trained_looking(net, seed: int):
    """Random batch-norm statistics, so that folding them in is tested and not the identity."""
    g = torch.Generator().manual_seed(seed)
    for m in net.modules():
        if isinstance(m, torch.nn.BatchNorm2d):
            m.running_mean.copy_(torch.randn(m.num_features, generator=g) * 0.3)
            m.running_var.copy_(torch.rand(m.num_features, generator=g) + 0.5)
            m.weight.data.copy_(torch.rand(m.num_features, generator=g) + 0.5)
            m.bias.data.copy_(torch.randn(m.num_features, generator=g) * 0.1)
    return net.eval()


@pytest.mark.parametrize("frozen", [True, False])
def test_the_segmenter_s_inference_copy_gives_the_trained_network_s_output(frozen):
    net = _trained_looking(unet(8), 0)
    x = torch.rand(1, 1, 148, 128).contiguous(memory_format=torch.channels_last)
    example = (torch.zeros((1, 1, 64, 32)),) if frozen else None
    fast = inference_copy(net, example)
    with torch.inference_mode():
        want, got = net(x), fast(x)
    assert got.shape == want.shape
    assert float((got - want).abs().max()) < 1e-4 * max(1.0, float(want.abs().max()))
    if not frozen:   # the one-channel first convolution is kept out of channels-last (its slow fallback)
        w = fast.e1[0].weight
        assert w.stride() == w.clone(memory_format=torch.contiguous_format).stride()
        assert fast.e1[2].weight.is_contiguous(memory_format=torch.channels_last)


def test_the_namer_s_inference_copy_gives_the_trained_network_s_output():
    cfg = CNNConfig()
    net = _trained_looking(segment_net(cfg, 12, 5), 1)
    x = torch.rand(6, 4, 32, 32).contiguous(memory_format=torch.channels_last)
    s = torch.randn(6, 12)
    fast = inference_copy(net, (x[:2], s[:2]))
    with torch.inference_mode():
        np.testing.assert_allclose(fast(x, s).numpy(), net(x, s).numpy(), rtol=1e-4, atol=1e-4)


@pytest.mark.parametrize("shape", [(148, 128), (64, 32), (200, 96), (36, 512)])
def test_opencv_runs_the_segmenter_as_torch_does_on_frames_of_any_size(shape):
    """The ONNX export read by cv2.dnn (opencv_infer.py) gives the trained U-Net's logits, on frames of
    other sizes than the one it was checked on (the bins and beams axes are left free)."""
    from sonardesk.core.segments.opencv_infer import OpenCVNet, opencv_copy
    net = _trained_looking(unet(8), 2)
    example = np.random.default_rng(0).random((1, 1, 64, 32), dtype=np.float32)
    cv = opencv_copy(inference_copy(net, channels_last=False), (example,), {2: "bins", 3: "beams"})
    assert isinstance(cv, OpenCVNet)
    x = np.random.default_rng(1).random((1, 1) + shape, dtype=np.float32) * 3
    with torch.inference_mode():
        want = net(torch.from_numpy(x)).numpy()
    got = cv(x)
    assert got.shape == want.shape
    assert float(np.abs(got - want).max()) < 1e-4 * max(1.0, float(np.abs(want).max()))


def test_the_segmenter_and_namer_give_the_same_answers_in_either_engine(monkeypatch):
    """SONARDESK_INFERENCE=torch keeps every network in TorchScript; the segments and the namer's
    probabilities are the same as OpenCV's (the patch-less namer, whose export has no patch input, too)."""
    from sonardesk.core.segments.cnn import SegmentCNN
    from sonardesk.core.segments.learned import LearnedSegmenter, SegmenterConfig
    net = _trained_looking(unet(8), 3)
    frame = np.random.default_rng(2).gamma(1.0, 1.0, (300, 96)).astype(np.float32)
    frame[100:130, 40:50] *= 12
    cfg = SegmenterConfig(range_step=3)
    runs = {}
    for engine in ("auto", "torch"):
        monkeypatch.setenv("SONARDESK_INFERENCE", engine)
        seg = LearnedSegmenter(cfg, net, threshold=0.5, min_px=5)
        runs[engine] = (seg.engine, seg.probability(frame))
    assert runs["auto"][0] == "opencv" and runs["torch"][0] == "torch"
    np.testing.assert_allclose(runs["auto"][1], runs["torch"][1], atol=1e-5)

    rng = np.random.default_rng(4)
    from sonardesk.core.segments.cnn import in_channels
    S = rng.standard_normal((5, 12)).astype(np.float32)
    for inputs, n_s in (("patch+features", 12), ("features", 10)):
        ccfg = CNNConfig(inputs=inputs, members=3)
        P = rng.random((5, in_channels(ccfg), 40, 40), dtype=np.float32)
        nets = [_trained_looking(segment_net(ccfg, n_s, 4), 5 + k) for k in range(3)]
        logits = {}
        for engine in ("auto", "torch"):
            monkeypatch.setenv("SONARDESK_INFERENCE", engine)
            m = SegmentCNN(ccfg, ["a", "b", "c", "d"])
            m.nets = nets
            logits[engine] = m._logits(P, S[:, :n_s])
            assert type(m.__dict__["_fast"][0]).__name__ == ("OpenCVNet" if engine == "auto" else "RecursiveScriptModule")
        np.testing.assert_allclose(logits["auto"], logits["torch"], rtol=1e-4, atol=1e-4)
