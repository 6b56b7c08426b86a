"""Containers and feature-wise layers for SparseTensors (BatchNorm, activations, Sequential)."""
from __future__ import annotations

from collections import OrderedDict

import torch
import torch.nn.functional as F
from torch import nn

from .sparse_tensor import SparseTensor


def _batch_norm_features(bn: nn.modules.batchnorm._BatchNorm, feats: torch.Tensor) -> torch.Tensor:
    """``bn`` on ``feats [N, C]``, except that 0 or 1 voxels in training use the running statistics
    (without updating them) instead of failing: such a batch has no usable batch statistics."""
    if feats.shape[0] <= 1 and bn.training and bn.track_running_stats:
        return F.batch_norm(feats, bn.running_mean, bn.running_var, bn.weight, bn.bias, False, 0.0, bn.eps)
    if feats.shape[0] == 0:
        return feats
    # the dense BatchNorm forward (SparseBatchNorm overrides forward to take a SparseTensor)
    return nn.modules.batchnorm._BatchNorm.forward(bn, feats)


def apply_to_features(module: nn.Module, x: SparseTensor) -> SparseTensor:
    """Run a plain (dense, per-row) module on the features of ``x``."""
    if isinstance(module, nn.modules.batchnorm._BatchNorm):
        return x.replace_feature(_batch_norm_features(module, x.features))
    return x.replace_feature(module(x.features))


class SparseBatchNorm(nn.BatchNorm1d):
    """BatchNorm over the voxels of a SparseTensor (features ``[N, C]``); safe with 0 or 1 voxels."""

    def forward(self, x: SparseTensor) -> SparseTensor:
        return x.replace_feature(_batch_norm_features(self, x.features))


class SparseReLU(nn.ReLU):
    """ReLU on SparseTensor features."""

    def forward(self, x: SparseTensor) -> SparseTensor:
        return x.replace_feature(F.relu(x.features, inplace=self.inplace))


class SparseActivation(nn.Module):
    """Any feature-wise module (e.g. ``nn.GELU()``, ``nn.LeakyReLU(0.1)``) applied to SparseTensor features."""

    def __init__(self, module: nn.Module):
        super().__init__()
        self.module = module

    def forward(self, x: SparseTensor) -> SparseTensor:
        return apply_to_features(self.module, x)


class SparseSequential(nn.Sequential):
    """``nn.Sequential`` for SparseTensors: sparse layers get the tensor, plain modules (BatchNorm1d,
    ReLU, Linear, Dropout, ...) get its features, as in spconv. Accepts modules or an OrderedDict."""

    def __init__(self, *args, **kwargs):
        if kwargs:
            args = (OrderedDict(list(args[0].items()) + list(kwargs.items())) if args else OrderedDict(kwargs),)
        super().__init__(*args)

    def forward(self, x: SparseTensor) -> SparseTensor:
        for module in self:
            x = module(x) if is_sparse_module(module) else apply_to_features(module, x)
        return x


def is_sparse_module(module: nn.Module) -> bool:
    """True for modules that take a SparseTensor (this package's layers, or any that declare it)."""
    return getattr(module, "takes_sparse_tensor", False) or type(module).__module__.startswith("lidar3d.sparse")
