"""CenterPoint (Yin et al. 2021): a BEV backbone (VoxelNet: voxels -> sparse 3D encoder -> BEV -> SECOND + FPN)
followed by the class-grouped CenterHead.

    points [N, 4 + C] --backbone (BACKBONES, input_type 'points', e.g. VoxelNet)--> BEV [B, C_b, H, W]
                      --neck (optional, NECKS)--> [B, C_n, H, W] --head (CenterHead)--> heatmaps + boxes

The backbone is built with ``in_channels``, ``voxel_size`` and ``point_cloud_range`` (when given here) and
reports ``out_channels`` and ``point_cloud_range``; the head gets both, so configs never repeat them.
GHA / Local / BigBird attention sits at the end of VoxelNet's sparse encoder
(``model.backbone.middle_encoder.attention``). The BEV map is W along x and H along y.
"""
from __future__ import annotations

import inspect
from typing import Any, Dict, List, Optional, Sequence

import torch
from torch import nn

from ...registry import BACKBONES, HEADS, MODELS, NECKS, build
from .input_checks import batch_points
from ...ops.batching import batch_size_of


def _build_with_known(cfg: dict, registry, **defaults):
    """``build`` passing only the defaults the part's constructor accepts (e.g. geometry it may not need)."""
    part = registry.get(cfg["type"])
    try:
        params = inspect.signature(part).parameters
        if not any(p.kind == p.VAR_KEYWORD for p in params.values()):
            defaults = {k: v for k, v in defaults.items() if k in params}
    except (TypeError, ValueError):
        pass
    return build(cfg, registry, **defaults)


@MODELS.register()
class CenterPoint(nn.Module):
    """CenterPoint detector (see module docstring).

    Args:
        class_names: dataset classes; ``gt_labels`` index into them.
        backbone: BACKBONES config taking ``(points, batch_size)`` and returning a BEV map or a list of maps.
        head: HEADS config (``CenterHead``), built with ``in_channels``, ``class_names``, ``point_cloud_range``.
        neck: optional NECKS config applied to the backbone output.
        in_channels, voxel_size, point_cloud_range: forwarded to the backbone when given (else its own).
    """

    def __init__(self, class_names: Sequence[str], backbone: dict, head: Optional[dict] = None,
                 neck: Optional[dict] = None, in_channels: Optional[int] = None,
                 voxel_size: Optional[Sequence[float]] = None, point_cloud_range: Optional[Sequence[float]] = None):
        super().__init__()
        self.class_names = list(class_names)
        defaults = {k: v for k, v in dict(in_channels=in_channels, voxel_size=voxel_size,
                                          point_cloud_range=point_cloud_range).items() if v is not None}
        self.backbone = _build_with_known(backbone, BACKBONES, **defaults)
        if getattr(self.backbone, "input_type", "points") != "points":
            raise TypeError(f"CenterPoint: backbone {type(self.backbone).__name__} must take points "
                            f"(input_type 'points'), got {self.backbone.input_type!r}")
        pcr = point_cloud_range if point_cloud_range is not None else getattr(self.backbone, "point_cloud_range", None)
        if pcr is None:
            raise ValueError("CenterPoint: point_cloud_range is needed (here or as a backbone attribute)")
        self.point_cloud_range = [float(v) for v in pcr]
        self.in_channels = in_channels if in_channels is not None else getattr(self.backbone, "in_channels", None)
        c = self.backbone.out_channels
        self.neck = build(neck, NECKS, in_channels=c) if neck else None
        if self.neck is not None:
            c = self.neck.out_channels
        elif isinstance(c, (list, tuple)):
            c = c[-1]
        self.head = build(head or dict(type="CenterHead"), HEADS, in_channels=int(c), class_names=self.class_names,
                          point_cloud_range=self.point_cloud_range)

    # ------------------------------------------------------------------ features
    def _points(self, batch: Dict[str, Any]) -> torch.Tensor:
        return batch_points(batch, self.in_channels, "CenterPoint")

    def extract_bev(self, batch: Dict[str, Any]) -> torch.Tensor:
        """BEV features ``[B, C, H, W]`` for the head."""
        pts = self._points(batch)
        x = self.backbone(pts, batch_size_of(batch))
        if self.neck is not None:
            x = self.neck(x)
        elif isinstance(x, (list, tuple)):
            x = x[-1]
        return x

    # ------------------------------------------------------------------ model contract
    def loss(self, batch: Dict[str, Any]) -> Dict[str, torch.Tensor]:
        return self.head.loss(self.extract_bev(batch), batch["gt_boxes"], batch["gt_labels"])

    @torch.no_grad()
    def predict(self, batch: Dict[str, Any]) -> List[Dict[str, torch.Tensor]]:
        return self.head.predict(self.extract_bev(batch))

    def forward(self, batch: Dict[str, Any], mode: str = "loss"):
        return self.loss(batch) if mode == "loss" else self.predict(batch)
