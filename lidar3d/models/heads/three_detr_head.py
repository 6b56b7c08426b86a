"""ThreeDETRHead: the 3DETR decoder. FPS query points, Fourier positional codes, box prediction, set losses.

Input: encoder tokens as dense per-sample tensors ``xyz [B, M, 3]`` (metres) and ``feats [B, M, C]``.
Coordinates are normalised to each sample's point-cloud box ``[lo, hi]`` (from the encoder points), as
in 3DETR, so one network serves rooms of any size. Queries are ``num_queries`` encoder points picked by
farthest point sampling; their Fourier code (random Gaussian projection of the normalised xyz, sin and
cos) goes through an MLP to become the query position embedding; the decoder content starts at zero.

Every decoder layer's output is decoded by the same MLP heads into:
``logits [B, Q, K + 1]`` (last = no object), ``center [B, Q, 3]`` (query point + offset, normalised),
``size [B, Q, 3]`` (sigmoid, fraction of the scene extent) and, unless ``axis_aligned``, angle bin
logits and residuals ``[B, Q, A]``. Training matches each layer's queries to the ground truth with the
Hungarian matcher and sums the set losses over layers (auxiliary losses at every layer).
"""
from __future__ import annotations

import math
from typing import Dict, List, Optional, Sequence

import torch
import torch.nn.functional as F
from torch import nn

from ...ops.boxes import (axis_aligned_giou_3d, axis_aligned_iou_3d, box_iou_bev, count_points_in_boxes,
                          greedy_suppression)
from ...registry import HEADS
from .three_detr_matcher import HungarianMatcher
from ...ops import farthest_point_sample


def _mlp(cin: int, hidden: int, cout: int, num_layers: int = 2) -> nn.Sequential:
    layers, c = [], cin
    for _ in range(num_layers - 1):
        layers += [nn.Linear(c, hidden), nn.ReLU(inplace=True)]
        c = hidden
    layers.append(nn.Linear(c, cout))
    return nn.Sequential(*layers)


class FourierCoords(nn.Module):
    """Fourier features of normalised xyz in [0, 1]: ``[..., 3] -> [..., channels]`` (sin | cos of 2 pi x B)."""

    def __init__(self, channels: int, scale: float = 1.0, seed: int = 0):
        super().__init__()
        if channels % 2:
            raise ValueError(f"FourierCoords: channels must be even, got {channels}")
        g = torch.Generator().manual_seed(seed)
        self.register_buffer("basis", torch.randn(3, channels // 2, generator=g) * scale)

    def forward(self, xyz01: torch.Tensor) -> torch.Tensor:
        proj = 2 * math.pi * xyz01 @ self.basis.to(xyz01)
        return torch.cat([proj.sin(), proj.cos()], dim=-1)


class DecoderLayer(nn.Module):
    """Pre-norm transformer decoder layer: query self-attention, cross-attention to encoder tokens, FFN."""

    def __init__(self, channels: int, ffn_channels: int, num_heads: int, dropout: float):
        super().__init__()
        self.self_attn = nn.MultiheadAttention(channels, num_heads, dropout=dropout, batch_first=True)
        self.cross_attn = nn.MultiheadAttention(channels, num_heads, dropout=dropout, batch_first=True)
        self.ffn = nn.Sequential(nn.Linear(channels, ffn_channels), nn.ReLU(inplace=True), nn.Dropout(dropout),
                                 nn.Linear(ffn_channels, channels))
        self.norms = nn.ModuleList(nn.LayerNorm(channels) for _ in range(3))
        self.drop = nn.Dropout(dropout)

    def forward(self, tgt, query_pos, memory, memory_pos):
        t = self.norms[0](tgt)
        tgt = tgt + self.drop(self.self_attn(t + query_pos, t + query_pos, t, need_weights=False)[0])
        t = self.norms[1](tgt)
        tgt = tgt + self.drop(self.cross_attn(t + query_pos, memory + memory_pos, memory, need_weights=False)[0])
        return tgt + self.drop(self.ffn(self.norms[2](tgt)))


@HEADS.register()
class ThreeDETRHead(nn.Module):
    """3DETR decoder + box heads + Hungarian set loss (see module docstring).

    Args:
        in_channels: encoder token width (inferred by the detector).
        class_names: the dataset's classes (``gt_labels`` index into them).
        num_queries, channels, ffn_channels, num_layers, num_heads, dropout: decoder shape.
        axis_aligned: predict no angle (ScanNet); otherwise ``num_angle_bins`` bins + residuals.
        matcher: costs ``dict(cost_class=1, cost_center=0, cost_giou=2)``.
        loss_weights: ``cls, center, size, giou, angle_cls, angle_reg`` (3DETR's defaults).
        no_object_weight: weight of the no-object class in the classification loss.
        test_cfg: how boxes are read out, as 3DETR's (and VoteNet's) evaluation does (see ``predict``):
            ``score_threshold`` on the objectness, ``nms_iou_threshold`` (class-aware; 3D IoU when
            axis-aligned, else BEV; None disables NMS), ``min_points_in_box`` (boxes holding fewer input
            points are dropped; 0 keeps them), ``per_class_proposal`` (every kept box once per class,
            scored p(class) x objectness; False: once, with its best class, scored by objectness) and
            ``max_per_sample`` (None: all).
    """

    def __init__(self, in_channels: int, class_names: Sequence[str], num_queries: int = 256, channels: int = 256,
                 ffn_channels: int = 256, num_layers: int = 8, num_heads: int = 4, dropout: float = 0.1,
                 axis_aligned: bool = True, num_angle_bins: int = 12, matcher: Optional[dict] = None,
                 loss_weights: Optional[dict] = None, no_object_weight: float = 0.2, fourier_scale: float = 1.0,
                 test_cfg: Optional[dict] = None):
        super().__init__()
        self.class_names = list(class_names)
        self.num_classes = len(self.class_names)
        self.num_queries = int(num_queries)
        self.axis_aligned = bool(axis_aligned)
        self.num_angle_bins = int(num_angle_bins)
        self.memory_proj = _mlp(in_channels, channels, channels)
        self.fourier = FourierCoords(channels, fourier_scale)
        self.query_proj = _mlp(channels, channels, channels)
        self.layers = nn.ModuleList(DecoderLayer(channels, ffn_channels, num_heads, dropout) for _ in range(num_layers))
        self.out_norm = nn.LayerNorm(channels)
        self.cls_head = _mlp(channels, channels, self.num_classes + 1, 3)
        self.center_head = _mlp(channels, channels, 3, 3)
        self.size_head = _mlp(channels, channels, 3, 3)
        if not self.axis_aligned:
            self.angle_cls_head = _mlp(channels, channels, self.num_angle_bins, 3)
            self.angle_res_head = _mlp(channels, channels, self.num_angle_bins, 3)
        self.matcher = HungarianMatcher(**(matcher or {}))
        weights = dict(cls=1.0, center=5.0, size=1.0, giou=0.0, angle_cls=0.1, angle_reg=0.5)
        unknown = set(loss_weights or {}) - set(weights)
        if unknown:
            raise KeyError(f"ThreeDETRHead.loss_weights: unknown key(s) {sorted(unknown)}; accepted {sorted(weights)}")
        self.loss_weights = {**weights, **(loss_weights or {})}
        cls_w = torch.ones(self.num_classes + 1)
        cls_w[-1] = float(no_object_weight)
        self.register_buffer("class_weight", cls_w, persistent=False)
        defaults = dict(score_threshold=0.05, nms_iou_threshold=0.25, min_points_in_box=5, per_class_proposal=True,
                        max_per_sample=None)
        unknown = set(test_cfg or {}) - set(defaults)
        if unknown:
            raise KeyError(f"ThreeDETRHead.test_cfg: unknown key(s) {sorted(unknown)}; accepted {sorted(defaults)}")
        self.test_cfg = {**defaults, **(test_cfg or {})}

    # ------------------------------------------------------------------ forward
    def forward(self, xyz: torch.Tensor, feats: torch.Tensor,
                query_xyz: Optional[torch.Tensor] = None) -> Dict[str, object]:
        """Decoder outputs of every layer. ``query_xyz [B, Q, 3]`` (metres) replaces the FPS queries, e.g.
        to place queries at known object centres (an upper bound of what the decoder can do)."""
        b, m, _ = xyz.shape
        lo = xyz.amin(1, keepdim=True)
        extent = (xyz.amax(1, keepdim=True) - lo).clamp_min(1e-3)
        xyz01 = (xyz - lo) / extent
        if query_xyz is not None:
            if query_xyz.dim() != 3 or query_xyz.shape[0] != b or query_xyz.shape[2] != 3:
                raise ValueError(f"ThreeDETRHead: query_xyz must be [B={b}, Q, 3], got {tuple(query_xyz.shape)}")
            query01 = (query_xyz.to(xyz) - lo) / extent
        else:
            q = min(self.num_queries, m)
            batch = torch.arange(b, device=xyz.device).repeat_interleave(m)
            idx = farthest_point_sample(xyz.reshape(b * m, 3), batch, q).view(b, q) - (torch.arange(b, device=xyz.device) * m)[:, None]
            query01 = xyz01.gather(1, idx[..., None].expand(b, q, 3))
        query_pos = self.query_proj(self.fourier(query01))
        memory = self.memory_proj(feats)
        memory_pos = self.fourier(xyz01)
        tgt = torch.zeros_like(query_pos)
        layers = []
        for layer in self.layers:
            tgt = layer(tgt, query_pos, memory, memory_pos)
            layers.append(self._decode(self.out_norm(tgt), query01, lo, extent))
        return dict(layers=layers, lo=lo, extent=extent)

    def _decode(self, x, query01, lo, extent) -> Dict[str, torch.Tensor]:
        center01 = query01 + self.center_head(x)
        size01 = torch.sigmoid(self.size_head(x))
        out = dict(logits=self.cls_head(x), center01=center01, size01=size01,
                   center=center01 * extent + lo, size=size01 * extent)
        if not self.axis_aligned:
            out["angle_logits"] = self.angle_cls_head(x)
            out["angle_res"] = self.angle_res_head(x)
        out["yaw"] = self._yaw(out)
        out["boxes"] = torch.cat([out["center"], out["size"], out["yaw"][..., None]], -1)
        return out

    def _yaw(self, out) -> torch.Tensor:
        if self.axis_aligned:
            return out["center"].new_zeros(out["center"].shape[:-1])
        bin_size = 2 * math.pi / self.num_angle_bins
        bins = out["angle_logits"].argmax(-1)
        res = out["angle_res"].gather(-1, bins[..., None])[..., 0]
        yaw = bins.to(res.dtype) * bin_size + res * (bin_size / 2)
        return yaw - torch.floor(yaw / (2 * math.pi) + 0.5) * 2 * math.pi

    # ------------------------------------------------------------------ training
    def loss(self, xyz: torch.Tensor, feats: torch.Tensor, gt_boxes: Sequence[torch.Tensor],
             gt_labels: Sequence[torch.Tensor], query_xyz: Optional[torch.Tensor] = None) -> Dict[str, torch.Tensor]:
        """Set losses of every decoder layer (summed; the last layer's matches drive the final boxes)."""
        out = self(xyz, feats, query_xyz)
        device = xyz.device
        gt_boxes = [torch.as_tensor(g, dtype=torch.float32, device=device).reshape(-1, g.shape[-1] if g.dim() == 2 else 7)
                    for g in gt_boxes]
        gt_labels = [torch.as_tensor(g, device=device).long().reshape(-1) for g in gt_labels]
        for i, (g, lab) in enumerate(zip(gt_boxes, gt_labels)):
            if g.shape[0] != lab.shape[0]:
                raise ValueError(f"sample {i}: {g.shape[0]} gt_boxes but {lab.shape[0]} gt_labels")
            if lab.numel() and (lab.min() < 0 or lab.max() >= self.num_classes):
                raise ValueError(f"sample {i}: gt_labels {lab.unique().tolist()} outside [0, {self.num_classes})")
        num_gt = max(sum(int(g.shape[0]) for g in gt_boxes), 1)
        w = self.loss_weights
        total = {k: xyz.new_zeros(()) for k in ("loss_cls", "loss_center", "loss_size", "loss_giou")}
        if not self.axis_aligned:
            total.update(loss_angle_cls=xyz.new_zeros(()), loss_angle_reg=xyz.new_zeros(()))
        lo, extent = out["lo"], out["extent"]
        for pred in out["layers"]:
            probs = pred["logits"].softmax(-1)
            matches = self.matcher(probs, pred["boxes"], gt_boxes, gt_labels)
            target_cls = torch.full(pred["logits"].shape[:2], self.num_classes, dtype=torch.long, device=device)
            bi = torch.cat([torch.full_like(q, i) for i, (q, _) in enumerate(matches)])
            qi = torch.cat([q for q, _ in matches])
            if len(qi):
                gtb = torch.cat([g[j, :7] for g, (_, j) in zip(gt_boxes, matches)])
                target_cls[bi, qi] = torch.cat([lab[j] for lab, (_, j) in zip(gt_labels, matches)])
            total["loss_cls"] = total["loss_cls"] + w["cls"] * F.cross_entropy(
                pred["logits"].transpose(1, 2), target_cls, weight=self.class_weight.to(pred["logits"]))
            if len(qi) == 0:
                zero = pred["center01"].sum() * 0.0
                for k in total:
                    if k != "loss_cls":
                        total[k] = total[k] + zero
                continue
            ext = extent[bi, 0]
            gt_c01 = (gtb[:, :3] - lo[bi, 0]) / ext
            gt_s01 = gtb[:, 3:6] / ext
            total["loss_center"] = total["loss_center"] + w["center"] * (pred["center01"][bi, qi] - gt_c01).abs().sum() / num_gt
            total["loss_size"] = total["loss_size"] + w["size"] * (pred["size01"][bi, qi] - gt_s01).abs().sum() / num_gt
            giou = axis_aligned_giou_3d(pred["boxes"][bi, qi, :6], gtb[:, :6], pairwise=False)
            total["loss_giou"] = total["loss_giou"] + w["giou"] * (1 - giou).sum() / num_gt
            if not self.axis_aligned:
                bin_size = 2 * math.pi / self.num_angle_bins
                yaw = torch.remainder(gtb[:, 6], 2 * math.pi)
                gbin = torch.floor(yaw / bin_size + 0.5).long() % self.num_angle_bins
                gres = (yaw - gbin.to(yaw.dtype) * bin_size)
                gres = (gres - torch.floor(gres / (2 * math.pi) + 0.5) * 2 * math.pi) / (bin_size / 2)
                logits = pred["angle_logits"][bi, qi]
                total["loss_angle_cls"] = total["loss_angle_cls"] + w["angle_cls"] * F.cross_entropy(
                    logits, gbin, reduction="sum") / num_gt
                res = pred["angle_res"][bi, qi].gather(1, gbin[:, None])[:, 0]
                total["loss_angle_reg"] = total["loss_angle_reg"] + w["angle_reg"] * F.smooth_l1_loss(
                    res, gres, reduction="sum") / num_gt
        total["num_gt"] = xyz.new_tensor(float(num_gt))
        return total

    # ------------------------------------------------------------------ inference
    @torch.no_grad()
    def predict(self, xyz: torch.Tensor, feats: torch.Tensor, query_xyz: Optional[torch.Tensor] = None,
                points: Optional[torch.Tensor] = None) -> List[Dict[str, torch.Tensor]]:
        """Per sample ``boxes_3d [K, 7]``, ``scores_3d [K]``, ``labels_3d [K]`` from the last decoder layer.

        3DETR's readout: objectness = 1 - p(no object). A query's box is kept when it holds at least
        ``min_points_in_box`` of the sample's input ``points [N, 4+]`` (batch index, x, y, z; None skips
        the test; when no box of a sample holds enough, its most object-like one stays), when its
        objectness exceeds ``score_threshold``, and when class-aware NMS in objectness order keeps it.
        With ``per_class_proposal`` each kept box is reported for every class with score
        p(class) x objectness, so a box whose best class is wrong still counts for the right one.
        """
        pred = self(xyz, feats, query_xyz)["layers"][-1]
        probs = pred["logits"].float().softmax(-1)
        class_probs = probs[..., :self.num_classes]
        objectness = 1.0 - probs[..., self.num_classes]
        labels = class_probs.argmax(-1)
        boxes = pred["boxes"].float()
        cfg = self.test_cfg
        min_points = int(cfg["min_points_in_box"])
        results = []
        for b in range(xyz.shape[0]):  # per sample; the point test and NMS inside are vectorised
            keep = objectness[b] > cfg["score_threshold"]
            if points is not None and min_points > 0:
                cloud = points[points[:, 0].long() == b, 1:4].to(boxes)
                filled = count_points_in_boxes(cloud, boxes[b]) >= min_points
                if not bool(filled.any()):
                    filled[objectness[b].argmax()] = True
                keep &= filled
            idx = keep.nonzero()[:, 0]
            idx = idx[objectness[b, idx].argsort(descending=True)]
            if cfg["nms_iou_threshold"] is not None and idx.numel():
                bx, lb = boxes[b, idx], labels[b, idx]
                iou = axis_aligned_iou_3d(bx, bx) if self.axis_aligned else box_iou_bev(bx, bx)
                idx = idx[greedy_suppression((iou > cfg["nms_iou_threshold"]) & (lb[:, None] == lb[None, :]))]
            if cfg["per_class_proposal"]:
                bx = boxes[b, idx].repeat_interleave(self.num_classes, 0)
                sc = (class_probs[b, idx] * objectness[b, idx, None]).reshape(-1)
                lb = torch.arange(self.num_classes, device=idx.device).repeat(idx.numel())
                order = sc.argsort(descending=True)
                bx, sc, lb = bx[order], sc[order], lb[order]
            else:
                bx, sc, lb = boxes[b, idx], objectness[b, idx], labels[b, idx]
            k = cfg["max_per_sample"]                                   # None keeps all
            results.append(dict(boxes_3d=bx[:k].cpu(), scores_3d=sc[:k].cpu(), labels_3d=lb[:k].cpu()))
        return results
