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
