"""An ensemble of segment CNNs as one network: the members' convolutions side by side as grouped
convolutions (groups = members), their first linear layers as one block-diagonal layer, and their last
layers as one that averages, so a single forward pass gives the members' mean logits exactly.

Why: on one core the naming of a frame's few segments is dominated by the per-layer cost of small
tensors, not by arithmetic; three members one after another took 2.56 ms against 1.41 ms for one. One
network of three times the channels pays that cost once. The members are never changed: this is built
from batch-norm-folded copies for inference only (torch_infer.inference_copy then traces it).
"""

from __future__ import annotations

import copy


def merged_ensemble(members: list):
    """One module whose forward(x, s) is the mean of the members' forward(x, s) (eval mode)."""
    import torch
    from torch import nn

    from .cnn import log_intensity
    from .torch_infer import fold_batch_norm

    folded = []
    for m in members:
        f = copy.deepcopy(m).eval()
        fold_batch_norm(f)
        folded.append(f)
    M = len(folded)
    use_patch = bool(folded[0].use_patch)

    class MergedSegmentNets(nn.Module):
        def __init__(self):
            super().__init__()
            self.use_patch, self.members = use_patch, M
            d_conv = 0
            if use_patch:
                convs = [[c for c in f.conv if isinstance(c, nn.Conv2d)] for f in folded]
                layers: list = []
                for j in range(len(convs[0])):
                    cs = [c[j] for c in convs]
                    g = nn.Conv2d(cs[0].in_channels * M, cs[0].out_channels * M, cs[0].kernel_size,
                                  padding=cs[0].padding, groups=M)
                    g.weight.data = torch.cat([c.weight.data for c in cs], 0)
                    g.bias.data = torch.cat([c.bias.data for c in cs], 0)
                    layers += [g, nn.ReLU()] + ([nn.MaxPool2d(2)] if j + 1 < len(convs[0]) else [])
                layers += [nn.AdaptiveAvgPool2d(1), nn.Flatten()]
                self.conv = nn.Sequential(*layers)
                d_conv = convs[0][-1].out_channels
            first = [f.head[0] for f in folded]
            last = [f.head[-1] for f in folded]
            h, n_s = first[0].out_features, first[0].in_features - d_conv
            self.first = nn.Linear(M * d_conv + n_s, M * h)
            W = torch.zeros(M * h, M * d_conv + n_s)
            for k, lin in enumerate(first):
                W[k * h:(k + 1) * h, k * d_conv:(k + 1) * d_conv] = lin.weight.data[:, :d_conv]
                W[k * h:(k + 1) * h, M * d_conv:] = lin.weight.data[:, d_conv:]
            self.first.weight.data = W
            self.first.bias.data = torch.cat([lin.bias.data for lin in first])
            self.last = nn.Linear(M * h, last[0].out_features)
            self.last.weight.data = torch.cat([lin.weight.data / M for lin in last], 1)
            self.last.bias.data = torch.stack([lin.bias.data for lin in last]).mean(0)

        def forward(self, x, s):
            parts = [s]
            if self.use_patch:
                x = log_intensity(x).repeat(1, self.members, 1, 1)
                parts.insert(0, self.conv(x))
            return self.last(torch.relu(self.first(torch.cat(parts, 1))))

    net = MergedSegmentNets().eval()
    for p in net.parameters():
        p.requires_grad_(False)
    return net
