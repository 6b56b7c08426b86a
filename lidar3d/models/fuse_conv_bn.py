"""Fold eval-mode BatchNorm into the dense conv before it, for inference.

A ``Conv{1,2,3}d`` or ``ConvTranspose{1,2,3}d`` directly followed by a ``BatchNorm`` of the same
dimension inside an ``nn.Sequential`` becomes one conv whose weight and bias absorb the BN's running
statistics and affine terms; the BN slot becomes ``nn.Identity``. The model computes the same
function (up to float rounding) with one memory pass fewer per pair: on CPU the CenterPoint BEV
backbone, FPN and head run faster (docs/benchmarks.md, "Detection latency"). Sparse convs and BNs
over sparse features are left alone. Only for inference: the folded model has no running
statistics left to update.
"""
from __future__ import annotations

from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval

_CONVS = {nn.Conv1d: nn.BatchNorm1d, nn.Conv2d: nn.BatchNorm2d, nn.Conv3d: nn.BatchNorm3d,
          nn.ConvTranspose1d: nn.BatchNorm1d, nn.ConvTranspose2d: nn.BatchNorm2d,
          nn.ConvTranspose3d: nn.BatchNorm3d}


def fuse_conv_bn(model: nn.Module) -> int:
    """Fold every (conv, BN) neighbour pair of ``model``'s ``nn.Sequential`` containers, in place.

    Returns the number of pairs folded. ``model`` must be in eval mode (a training BN normalises
    with batch statistics, which a folded conv cannot reproduce).
    """
    if model.training:
        raise RuntimeError("fuse_conv_bn: call model.eval() first; folding uses the BN running statistics")
    folded = 0
    for seq in [m for m in model.modules() if isinstance(m, nn.Sequential)]:
        names = list(seq._modules)
        for conv_name, bn_name in zip(names, names[1:]):
            conv, bn = seq._modules[conv_name], seq._modules[bn_name]
            if type(conv) not in _CONVS or type(bn) is not _CONVS[type(conv)]:
                continue
            if not bn.track_running_stats or bn.running_mean is None:
                continue
            seq._modules[conv_name] = fuse_conv_bn_eval(conv, bn, transpose=isinstance(conv, nn.modules.conv._ConvTransposeNd))
            seq._modules[bn_name] = nn.Identity()
            folded += 1
    return folded
