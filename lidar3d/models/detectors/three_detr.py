"""ThreeDETR: 3DETR (Misra et al. 2021) with a swappable encoder attention (thesis ch. 7.4.3).

    points [N, 4 + C] (batch, x, y, z, feats...)
      -> PointNet++ set abstraction: ``num_points`` FPS centres per sample, ball-query groups, MLP + max
      -> transformer encoder: an ``AttentionBlock`` whose ``attention.type`` is Full / Local / BigBird / GHA
         (optionally 3DETR-m style: one layer, a second set abstraction that halves the points, the rest)
      -> ThreeDETRHead: FPS queries, decoder, boxes, Hungarian set loss.

Every sample keeps exactly ``num_points`` encoder tokens (FPS repeats points of small clouds), so the
decoder works on dense ``[B, M, C]`` tensors.
"""
from __future__ import annotations

import copy
from typing import Any, Dict, List, Optional, Sequence

import torch
from torch import nn

from ...registry import ATTENTION, HEADS, MODELS, build
from .input_checks import batch_points
from ..backbones.pointnet2 import SetAbstraction
from ...attention import Tokens
from ...ops.batching import batch_size_of


@MODELS.register()
class ThreeDETR(nn.Module):
    """3DETR detector (see module docstring).

    Args:
        class_names: dataset classes (``gt_labels`` index into them); passed to the head.
        in_channels: point columns after the batch index, x, y, z included (6 for xyz + rgb).
        num_points, sa_radius, sa_num_samples, sa_channels: the pre-encoder set abstraction.
        encoder: ``AttentionBlock`` config (built with ``in_channels`` = set-abstraction width).
        encoder_pooling: None, or ``dict(num_points=..., radius=..., num_samples=...)`` for 3DETR-m's
            intermediate pooling after the encoder's first layer. 3DETR-m's distance masking is the
            Full attention's ``mask_radius`` (per-layer lists are split across the pooling).
        head: ``ThreeDETRHead`` config (built with ``in_channels`` and ``class_names``).
    """

    def __init__(self, class_names: Sequence[str], in_channels: int = 3, num_points: int = 2048,
                 sa_radius: float = 0.2, sa_num_samples: int = 64, sa_channels: Sequence[int] = (64, 128, 256),
                 encoder: Optional[dict] = None, encoder_pooling: Optional[dict] = None,
                 head: Optional[dict] = None):
        super().__init__()

        if in_channels < 3:
            raise ValueError(f"ThreeDETR: in_channels counts x, y, z and must be >= 3, got {in_channels}")
        self.class_names = list(class_names)
        self.in_channels = int(in_channels)
        self.num_points = int(num_points)
        self.pre_encoder = SetAbstraction(in_channels - 3, num_points, [sa_radius], [sa_num_samples], [list(sa_channels)])
        c = self.pre_encoder.out_channels
        encoder = copy.deepcopy(encoder or dict(type="AttentionBlock", attention=dict(type="Full"), channels=256,
                                                ffn_channels=128, num_layers=3, num_heads=4, pos_embed=None))
        self.pooling = None
        if encoder_pooling is not None:
            pool = dict(encoder_pooling)
            unknown = set(pool) - {"num_points", "radius", "num_samples"}
            if unknown:
                raise KeyError(f"ThreeDETR.encoder_pooling: unknown key(s) {sorted(unknown)}")
            layers = int(encoder.get("num_layers", 3))
            if layers < 2:
                raise ValueError("ThreeDETR: intermediate pooling needs an encoder with >= 2 layers")
            first = dict(encoder, num_layers=1)
            rest = dict(encoder, num_layers=layers - 1)
            radius = encoder.get("attention", {}).get("mask_radius")
            if isinstance(radius, (list, tuple)):  # per-layer distance masks follow their layers
                first["attention"] = dict(encoder["attention"], mask_radius=list(radius[:1]))
                rest["attention"] = dict(encoder["attention"], mask_radius=list(radius[1:]))
            self.encoder = build(first, ATTENTION, in_channels=c)
            self.pooling = SetAbstraction(c, int(pool["num_points"]), [float(pool["radius"])],
                                          [int(pool["num_samples"])], [[c, c]], use_xyz=True)
            self.encoder_after_pooling = build(rest, ATTENTION, in_channels=c)
        else:
            self.encoder = build(encoder, ATTENTION, in_channels=c)
        self.head = build(head or dict(type="ThreeDETRHead"), HEADS, in_channels=c, class_names=self.class_names)

    # ------------------------------------------------------------------ features
    def _points(self, batch: Dict[str, Any]) -> torch.Tensor:
        return batch_points(batch, self.in_channels, "ThreeDETR")

    def encode(self, batch: Dict[str, Any]):
        """Encoder tokens as dense ``xyz [B, M, 3]``, ``feats [B, M, C]``."""

        pts = self._points(batch)
        bsz = batch_size_of(batch)
        ids = pts[:, 0].long()
        counts = torch.bincount(ids, minlength=bsz)
        if bool((counts == 0).any()):
            raise ValueError(f"ThreeDETR: sample(s) {(counts == 0).nonzero()[:, 0].tolist()} have no points")
        xyz = pts[:, 1:4].contiguous()
        feats = pts[:, 4:] if self.in_channels > 3 else None
        rows, f = self.pre_encoder(xyz, feats, ids, counts)
        xyz, ids = xyz[rows], ids[rows]
        tokens = self.encoder(Tokens.from_points(xyz, f, ids))
        if self.pooling is not None:
            counts = torch.bincount(ids, minlength=bsz)
            rows, f = self.pooling(xyz, tokens.features, ids, counts)
            xyz, ids = xyz[rows], ids[rows]
            tokens = self.encoder_after_pooling(Tokens.from_points(xyz, f, ids))
        m = xyz.shape[0] // bsz
        return xyz.view(bsz, m, 3), tokens.features.view(bsz, m, -1)

    # ------------------------------------------------------------------ model contract
    def loss(self, batch: Dict[str, Any]) -> Dict[str, torch.Tensor]:
        xyz, feats = self.encode(batch)
        return self.head.loss(xyz, feats, batch["gt_boxes"], batch["gt_labels"])

    @torch.no_grad()
    def predict(self, batch: Dict[str, Any]) -> List[Dict[str, torch.Tensor]]:
        xyz, feats = self.encode(batch)                      # checks batch['points'] once
        return self.head.predict(xyz, feats, points=batch["points"][:, :4])

    def forward(self, batch: Dict[str, Any], mode: str = "loss"):
        return self.loss(batch) if mode == "loss" else self.predict(batch)
