"""Inference copies of the small segment networks: batch norm folded into the convolution before it and
the weights laid out channels-last, which is what makes a frame fit a one-core time budget (the U-Net
on a 440 x 128 ARIS frame on one core: about 31 ms as trained, 16 ms folded and channels-last). The trained
network is never changed; stored weights stay the trained ones.
"""

from __future__ import annotations

import copy


def _fold(module) -> None:
    """Fold every Conv2d followed by BatchNorm2d inside a Sequential, in place (recursively)."""
    from torch import nn
    from torch.nn.utils.fusion import fuse_conv_bn_eval

    for name, child in module.named_children():
        if isinstance(child, nn.Sequential):
            mods, out, i = list(child), [], 0
            while i < len(mods):
                if isinstance(mods[i], nn.Conv2d) and i + 1 < len(mods) and isinstance(mods[i + 1], nn.BatchNorm2d):
                    out.append(fuse_conv_bn_eval(mods[i], mods[i + 1]))
                    i += 2
                else:
                    _fold(mods[i])
                    out.append(mods[i])
                    i += 1
            setattr(module, name, nn.Sequential(*out))
        else:
            _fold(child)


def inference_copy(net, channels_last: bool = True):
    """An evaluation-mode copy of net with batch norm folded in (and channels-last weights)."""
    import torch

    fast = copy.deepcopy(net).eval()
    _fold(fast)
    if channels_last:
        fast = fast.to(memory_format=torch.channels_last)
    for p in fast.parameters():
        p.requires_grad_(False)
    return fast
