"""SegHead: per-voxel or per-point class logits from backbone features, and their cross-entropy loss."""
from __future__ import annotations

from typing import Dict, Optional, Sequence

import torch
from torch import nn

from ...registry import HEADS, LOSSES, build


@HEADS.register()
class SegHead(nn.Module):
    """``feats [N, C] -> logits [N, num_classes]``.

    ``channels`` adds hidden layers (Linear + BatchNorm + ReLU each) before the classifier; the default
    ``()`` is the single linear classifier MinkUNet uses. ``dropout`` applies before the classifier.
    ``loss`` is a LOSSES config (cross entropy with ignore index -1 unless told otherwise).
    """

    def __init__(self, in_channels: int, num_classes: int, channels: Sequence[int] = (),
                 dropout: float = 0.0, loss: Optional[dict] = None):
        super().__init__()
        if num_classes < 1:
            raise ValueError(f"SegHead: num_classes must be >= 1, got {num_classes}")
        layers = []
        c = in_channels
        for h in channels:
            layers += [nn.Linear(c, h, bias=False), nn.BatchNorm1d(h), nn.ReLU(inplace=True)]
            c = h
        self.hidden = nn.Sequential(*layers)
        self.dropout = nn.Dropout(dropout) if dropout > 0 else nn.Identity()
        self.classifier = nn.Linear(c, num_classes)
        self.in_channels = in_channels
        self.num_classes = num_classes
        self.loss_fn = build(loss or dict(type="CrossEntropyLoss", ignore_index=-1), LOSSES)

    def forward(self, feats: torch.Tensor) -> torch.Tensor:
        if feats.shape[0] == 0:  # BatchNorm refuses an empty batch; the answer is simply empty
            return feats.new_zeros((0, self.num_classes)) + 0.0 * self.classifier.bias.sum()
        return self.classifier(self.dropout(self.hidden(feats)))

    def loss(self, logits: torch.Tensor, labels: torch.Tensor) -> Dict[str, torch.Tensor]:
        """``dict(loss_sem=...)`` for ``labels int64 [N]`` (-1 = unlabelled)."""
        return dict(loss_sem=self.loss_fn(logits, labels))
