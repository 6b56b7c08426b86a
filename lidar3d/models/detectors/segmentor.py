"""Segmentor: points -> (voxels ->) backbone -> SegHead -> per-point semantic labels.

Two kinds of backbone plug in, told apart by the backbone's ``input_type`` attribute:

* ``'sparse'`` (MinkUNet): the segmentor quantises each sample's points to a grid of ``voxel_size``
  metres, averages the point columns (x, y, z, features...) inside each voxel into the voxel's feature,
  runs the backbone on the resulting SparseTensor (stride 1 in, stride 1 out, same rows), trains the
  head on the majority label of each voxel, and at test time gives every point the label of its voxel.
* ``'points'`` (PointNet++): the batch points go to the backbone as they are; logits are per point.

Voxels come from :func:`lidar3d.ops.voxelize` without a range: each sample's grid starts at its own
minimum corner, so every point lies in a voxel and gets a label. Points beyond a range of interest are
removed before the model, with the ``PointsRangeFilter`` transform, for labels and predictions alike.
"""
from __future__ import annotations

from typing import Any, Dict, List, Optional, Tuple

import torch
from torch import nn

from ...registry import BACKBONES, HEADS, MODELS, build
from .input_checks import require_finite_points
import inspect
from ...ops.batching import batch_size_of
from ...ops.voxelize import voxelize
from ...sparse import SparseTensor


def voxel_majority_label(voxel_index: torch.Tensor, labels: torch.Tensor, num_voxels: int,
                         num_classes: int, ignore_index: int = -1) -> torch.Tensor:
    """Most frequent non-ignored label of the points in each voxel (``ignore_index`` if none).

    Args:
        voxel_index: int64 ``[N]`` voxel of each point; labels: int64 ``[N]``.
    Returns:
        int64 ``[num_voxels]``.
    """
    valid = (labels != ignore_index) & (labels >= 0) & (labels < num_classes)
    counts = torch.zeros(num_voxels * num_classes, dtype=torch.long, device=labels.device)
    counts.index_add_(0, voxel_index[valid] * num_classes + labels[valid],
                      torch.ones_like(labels[valid]))
    counts = counts.view(num_voxels, num_classes)
    best = counts.argmax(1)
    return torch.where(counts.sum(1) > 0, best, torch.full_like(best, ignore_index))


def _init_params(cls) -> set:
    return set(inspect.signature(cls).parameters)


@MODELS.register()
class Segmentor(nn.Module):
    """Semantic segmentation model (see module docstring).

    Args:
        backbone: BACKBONES config; built with ``in_channels`` (point columns after the batch index).
        head: HEADS config (``SegHead``); built with ``in_channels=backbone.out_channels`` and
            ``num_classes``.
        num_classes: number of semantic classes (labels ``0..K-1``; -1 is unlabelled).
        in_channels: point columns used as input features, x, y, z included (e.g. 6 for xyz + rgb).
        voxel_size: metres, one float or (x, y, z); needed by sparse backbones.
        ignore_index: label that does not count (default -1).
    """

    def __init__(self, backbone: dict, head: dict, num_classes: int, in_channels: int = 3,
                 voxel_size: Optional[Any] = None, ignore_index: int = -1):
        super().__init__()
        self.num_classes = int(num_classes)
        self.in_channels = int(in_channels)
        self.ignore_index = int(ignore_index)
        extra = {}
        if voxel_size is not None and "voxel_size" in _init_params(BACKBONES.get(backbone["type"])):
            extra["voxel_size"] = voxel_size  # attention inside the backbone places tokens in metres
        self.backbone = build(backbone, BACKBONES, in_channels=self.in_channels, **extra)
        self.input_type = getattr(self.backbone, "input_type", "sparse")
        if self.input_type not in ("sparse", "points"):
            raise ValueError(f"Segmentor: backbone {type(self.backbone).__name__} has input_type "
                             f"{self.input_type!r}; expected 'sparse' or 'points'")
        self.head = build(head, HEADS, in_channels=self.backbone.out_channels, num_classes=self.num_classes)
        if self.input_type == "sparse":
            if voxel_size is None:
                raise ValueError("Segmentor: a sparse backbone needs voxel_size (metres)")
            vs = torch.as_tensor(voxel_size, dtype=torch.float32).reshape(-1)
            if vs.numel() == 1:
                vs = vs.repeat(3)
            if vs.numel() != 3 or bool((vs <= 0).any()):
                raise ValueError(f"Segmentor: voxel_size must be one positive float or 3, got {voxel_size}")
            self.register_buffer("voxel_size", vs, persistent=False)
        else:
            self.voxel_size = None

    # ----------------------------------------------------------------------------------------- input
    def _check_points(self, batch: Dict[str, Any]) -> torch.Tensor:
        if "points" not in batch:
            raise KeyError("Segmentor: the batch has no 'points'")
        points = batch["points"]
        if not isinstance(points, torch.Tensor) or points.dim() != 2:
            raise TypeError("Segmentor: batch['points'] must be a collated tensor [N, 4 + C] (batch, x, y, z, ...)")
        if points.shape[1] != 1 + self.in_channels:
            raise ValueError(f"Segmentor: points have {points.shape[1] - 1} columns after the batch index "
                             f"but the model was built with in_channels={self.in_channels}")
        return require_finite_points(points, "Segmentor")

    def voxelize(self, points: torch.Tensor, batch_size: int) -> Tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Quantise ``points [N, 4 + C]`` (batch column first) with :func:`lidar3d.ops.voxelize`.

        Returns:
            coords: int32 ``[V, 4]`` unique (batch, x, y, z) voxel indices, sorted.
            feats: float ``[V, in_channels]`` mean of the point columns in each voxel.
            point2voxel: int64 ``[N]`` row of ``coords`` holding each point.
        """
        v = voxelize(points, self.voxel_size.tolist(), None, mode="dynamic", reduce="mean")
        return v.coords, v.features, v.point2voxel

    # --------------------------------------------------------------------------------------- forward
    def _logits(self, batch: Dict[str, Any]) -> Tuple[torch.Tensor, Optional[torch.Tensor], torch.Tensor]:
        """Per-voxel (sparse) or per-point logits, the point -> voxel map (or None), and the points."""
        points = self._check_points(batch)
        batch_size = batch_size_of(batch)
        if self.input_type == "points":
            feats = self.backbone.forward_points(points, batch_size) if points.shape[0] else \
                points.new_zeros((0, self.backbone.out_channels))
            return self.head(feats), None, points
        if points.shape[0] == 0:
            empty = points.new_zeros((0, self.backbone.out_channels)) + 0.0 * sum(
                p.sum() for p in self.backbone.parameters())
            return self.head(empty), torch.zeros(0, dtype=torch.long, device=points.device), points

        coords, feats, point2voxel = self.voxelize(points, batch_size)
        out = self.backbone(SparseTensor(feats, coords, stride=1, batch_size=batch_size))
        voxel_feats = out.features if hasattr(out, "features") else out
        if voxel_feats.shape[0] != coords.shape[0]:
            raise RuntimeError(f"Segmentor: backbone returned {voxel_feats.shape[0]} rows for "
                               f"{coords.shape[0]} input voxels (a sparse backbone must end at stride 1)")
        return self.head(voxel_feats), point2voxel, points

    def loss(self, batch: Dict[str, Any]) -> Dict[str, torch.Tensor]:
        if "pts_semantic_mask" not in batch:
            raise KeyError("Segmentor.loss: the batch has no 'pts_semantic_mask' (per-point labels)")
        labels = torch.as_tensor(batch["pts_semantic_mask"]).to(batch["points"].device).long()
        logits, point2voxel, points = self._logits(batch)
        if labels.shape[0] != points.shape[0]:
            raise ValueError(f"Segmentor.loss: {labels.shape[0]} labels for {points.shape[0]} points")
        if point2voxel is not None:
            labels = voxel_majority_label(point2voxel, labels, logits.shape[0], self.num_classes,
                                          self.ignore_index)
        losses = self.head.loss(logits, labels)
        with torch.no_grad():
            valid = labels != self.ignore_index
            acc = (logits.argmax(1)[valid] == labels[valid]).float().mean() if bool(valid.any()) \
                else logits.new_zeros(())
        losses["acc"] = acc
        return losses

    @torch.no_grad()
    def predict(self, batch: Dict[str, Any], return_logits: bool = False) -> List[Dict[str, Any]]:
        """One ``dict(pts_semantic_mask=int64 [N_i])`` per sample (CPU); with ``return_logits`` also
        ``pts_semantic_logits float [N_i, K]``."""
        logits, point2voxel, points = self._logits(batch)
        point_logits = logits if point2voxel is None else logits[point2voxel]
        labels = point_logits.argmax(1)
        batch_size = batch_size_of(batch)
        counts = torch.diff(batch["offsets"]).tolist() if "offsets" in batch else \
            torch.bincount(points[:, 0].long(), minlength=batch_size)[:batch_size].tolist()
        out = []
        for lab, lg in zip(labels.split(counts), point_logits.split(counts)):
            pred = dict(pts_semantic_mask=lab.cpu())
            if return_logits:
                pred["pts_semantic_logits"] = lg.float().cpu()
            out.append(pred)
        return out

    def forward(self, batch: Dict[str, Any], mode: str = "loss"):
        if mode == "loss":
            return self.loss(batch)
        if mode == "predict":
            return self.predict(batch)
        raise ValueError(f"Segmentor.forward: mode must be 'loss' or 'predict', got {mode!r}")
