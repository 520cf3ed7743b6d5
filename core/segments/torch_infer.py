"""Inference copies of the small segment networks, which is what makes a frame fit a one-core time
budget: batch norm folded into the convolution before it, weights channels-last, and then the network
traced and frozen by TorchScript (constant weights, convolution + ReLU fused by oneDNN). On one core, the
U-Net on a 220 x 128 input (an ARIS frame at range_step 2): about 10-13 ms as trained, 7-8 ms folded
and channels-last, 5.4 ms frozen (measured, medians of 60 runs). A convolution of one input channel
(the U-Net's first) keeps the plain layout: oneDNN has no channels-last kernel for it and torch falls
back to a slow one: 1.1 ms against 0.09 ms for that layer on a 148 x 128 input (range_step 3), and the
frozen U-Net 8.8 -> 6.2 ms (medians of 150 runs taken in turn, on a busy machine; outputs the same).
The trained network is never changed and the stored weights stay the trained ones. `torch.jit.freeze`
is deprecated in favour of `torch.compile`, which needs a C++ compiler at run time and tens of seconds
to start: where freezing is unavailable or fails, the folded eager copy is used, with the same outputs.
Where OpenCV's DNN engine runs a network as torch does, that is faster still and is used instead
(opencv_infer.py); the folded eager copy is then what is exported, and the frozen one the fallback.
"""

from __future__ import annotations

import copy
import warnings


def fold_batch_norm(module) -> None:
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
                    fold_batch_norm(mods[i])
                    out.append(mods[i])
                    i += 1
            setattr(module, name, nn.Sequential(*out))
        else:
            fold_batch_norm(child)


def inference_copy(net, example: tuple | None = None, channels_last: bool = True):
    """An evaluation-mode copy of net with batch norm folded in (channels-last weights); with example
    inputs, traced on them and frozen. Inputs to the copy should be channels-last too."""
    import torch

    fast = copy.deepcopy(net).eval()
    fold_batch_norm(fast)
    if channels_last:
        fast = fast.to(memory_format=torch.channels_last)
        for m in fast.modules():     # one input channel: a slow fallback in channels-last (above).
            if isinstance(m, torch.nn.Conv2d) and m.in_channels == 1:   # clone: contiguous() keeps the
                m.weight.data = m.weight.data.clone(memory_format=torch.contiguous_format)  # strides
    for p in fast.parameters():
        p.requires_grad_(False)
    if example is None:
        return fast
    try:
        with warnings.catch_warnings(), torch.no_grad():
            warnings.simplefilter("ignore")
            frozen = torch.jit.freeze(torch.jit.trace(fast, example, check_trace=False))
            frozen(*example)                     # the first call specialises; fail here, not in use
        return frozen
    except Exception:                            # no TorchScript in this torch: the eager copy
        return fast
