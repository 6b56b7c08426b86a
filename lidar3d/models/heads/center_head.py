"""CenterHead: CenterPoint's class-grouped heatmap + box-regression head on a BEV feature map.

Input ``[B, C, H, W]`` BEV features, W along x and H along y (row ``iy`` covers
``y in [y_min + iy * cell_y, y_min + (iy + 1) * cell_y)``). The cell size is the point-cloud range divided
by the map size, so the head works at any backbone stride. Each class group ("task") has its own
heatmap (one channel per class) and regression branches: ``reg`` (2, sub-cell centre offset), ``height``
(1, z of the gravity centre), ``dim`` (3, log size), ``rot`` (2, sin and cos yaw) and ``vel`` (2) when
the dataset has velocity.
"""
from __future__ import annotations

from typing import Dict, List, Optional, Sequence

import torch
import torch.nn.functional as F
from torch import nn

from ...ops.boxes import circle_nms, decode_boxes_from_grid, nms_bev
from ...registry import HEADS, LOSSES, build
from .center_head_targets import build_center_targets, split_groups


def _conv_bn_relu(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


class SeparateHead(nn.Module):
    """One branch per regressed quantity (conv-bn-relu then a 3x3 conv), plus the class heatmap."""

    def __init__(self, in_channels: int, heads: Dict[str, int], head_channels: int, num_convs: int,
                 heatmap_bias: float):
        super().__init__()
        self.branches = nn.ModuleDict()
        for name, out in heads.items():
            layers = [_conv_bn_relu(in_channels if i == 0 else head_channels, head_channels) for i in range(num_convs - 1)]
            final = nn.Conv2d(head_channels if num_convs > 1 else in_channels, out, 3, padding=1)
            if name == "heatmap":
                nn.init.constant_(final.bias, heatmap_bias)
            self.branches[name] = nn.Sequential(*layers, final)

    def forward(self, x: torch.Tensor) -> Dict[str, torch.Tensor]:
        return {name: branch(x) for name, branch in self.branches.items()}


@HEADS.register()
class CenterHead(nn.Module):
    """CenterPoint head. ``loss(feats, gt_boxes, gt_labels)`` and ``predict(feats)`` (see module docstring).

    Args:
        in_channels: channels of the BEV map (inferred by the detector from the neck).
        class_names: the dataset's classes; ``gt_labels`` index into it.
        point_cloud_range: (x_min, y_min, z_min, x_max, y_max, z_max) metres, from the detector.
        tasks: class groups, e.g. ``[['car'], ['truck', 'bus']]``; None = one group of all classes.
        with_velocity: regress (vx, vy) from gt_boxes columns 7:9.
        share_channels / head_channels / num_head_convs: widths of the shared conv and branches.
        gaussian_overlap, min_radius: heatmap radius (CenterNet rule, in cells, at least ``min_radius``).
        loss_heatmap / loss_bbox: LOSSES configs; ``code_weights`` scale the 8 (+2) regression terms.
        test_cfg: ``max_per_task`` (top-K), ``score_threshold``, ``nms_type`` ('circle' | 'rotate' | None),
            ``nms_radius`` (metres, one value or one per task), ``nms_iou_threshold``, ``pre_max_size``,
            ``post_max_size``, ``post_center_range`` (6 values; None = point_cloud_range grown by 10 m).
    """

    def __init__(self, in_channels: int, class_names: Sequence[str], point_cloud_range: Sequence[float],
                 tasks: Optional[list] = None, with_velocity: bool = False, share_channels: int = 64,
                 head_channels: int = 64, num_head_convs: int = 2, gaussian_overlap: float = 0.1,
                 min_radius: int = 2, loss_heatmap: Optional[dict] = None, loss_bbox: Optional[dict] = None,
                 code_weights: Optional[Sequence[float]] = None, bbox_weight: float = 0.25,
                 test_cfg: Optional[dict] = None, voxel_size: Optional[Sequence[float]] = None):
        super().__init__()
        del voxel_size  # accepted for configs shared with the detector; the head infers its cell size
        self.class_names = list(class_names)
        self.groups = split_groups(self.class_names, tasks)
        self.pc_range = [float(v) for v in point_cloud_range]
        if len(self.pc_range) != 6:
            raise ValueError(f"CenterHead: point_cloud_range needs 6 values, got {point_cloud_range}")
        self.with_velocity = bool(with_velocity)
        self.num_extra = 2 if with_velocity else 0
        self.gaussian_overlap, self.min_radius = float(gaussian_overlap), int(min_radius)
        self.shared = _conv_bn_relu(in_channels, share_channels)
        heads = dict(reg=2, height=1, dim=3, rot=2)
        if with_velocity:
            heads["vel"] = 2
        self.reg_names = list(heads)
        self.task_heads = nn.ModuleList(
            SeparateHead(share_channels, dict(heatmap=len(g), **heads), head_channels, num_head_convs, -2.19)
            for g in self.groups)
        self.loss_heatmap = build(loss_heatmap or dict(type="GaussianFocalLoss"), LOSSES)
        ncode = 8 + self.num_extra
        cw = list(code_weights) if code_weights is not None else [1.0] * 8 + [0.2] * self.num_extra
        if len(cw) != ncode:
            raise ValueError(f"CenterHead: code_weights needs {ncode} values, got {len(cw)}")
        self.loss_bbox = build(loss_bbox or dict(type="L1Loss"), LOSSES, code_weights=cw)
        self.bbox_weight = float(bbox_weight)
        defaults = dict(max_per_task=100, score_threshold=0.1, nms_type="circle", nms_radius=1.0,
                        nms_iou_threshold=0.2, pre_max_size=1000, post_max_size=83, post_center_range=None)
        unknown = set(test_cfg or {}) - set(defaults)
        if unknown:
            raise KeyError(f"CenterHead.test_cfg: unknown key(s) {sorted(unknown)}; accepted {sorted(defaults)}")
        self.test_cfg = {**defaults, **(test_cfg or {})}

    # ------------------------------------------------------------------ geometry
    def cell_size(self, feats: torch.Tensor):
        h, w = feats.shape[-2:]
        return ((self.pc_range[3] - self.pc_range[0]) / w, (self.pc_range[4] - self.pc_range[1]) / h)

    def forward(self, feats: torch.Tensor) -> List[Dict[str, torch.Tensor]]:
        """Per task: ``heatmap [B, K_t, H, W]`` logits and one ``[B, D, H, W]`` map per regression branch."""
        x = self.shared(feats)
        return [head(x) for head in self.task_heads]

    # ------------------------------------------------------------------ training
    def loss(self, feats: torch.Tensor, gt_boxes: Sequence[torch.Tensor],
             gt_labels: Sequence[torch.Tensor]) -> Dict[str, torch.Tensor]:
        """Focal heatmap loss + L1 box loss at the object centres, summed over tasks."""
        outs = self(feats)
        h, w = feats.shape[-2:]
        cell = self.cell_size(feats)
        losses = {"loss_heatmap": feats.new_zeros(()), "loss_bbox": feats.new_zeros(())}
        num_pos = 0
        for group, out in zip(self.groups, outs):
            t = build_center_targets([g.to(feats.device) for g in gt_boxes], [g.to(feats.device) for g in gt_labels],
                                     group, (h, w), self.pc_range[:2], cell, self.num_extra,
                                     self.gaussian_overlap, self.min_radius)
            losses["loss_heatmap"] = losses["loss_heatmap"] + self.loss_heatmap(out["heatmap"], t.heatmap)
            reg = torch.cat([out[n] for n in self.reg_names], dim=1)  # [B, D, H, W]
            pred = reg[t.batch, :, t.iy, t.ix]  # [P, D]
            losses["loss_bbox"] = losses["loss_bbox"] + self.bbox_weight * self.loss_bbox(pred, t.targets.to(pred))
            num_pos += int(t.batch.numel())
        losses["num_pos"] = feats.new_tensor(float(num_pos))
        return losses

    # ------------------------------------------------------------------ inference
    @torch.no_grad()
    def predict(self, feats: torch.Tensor) -> List[Dict[str, torch.Tensor]]:
        """Per sample: ``boxes_3d [K, 7 (+2)]``, ``scores_3d [K]``, ``labels_3d int64 [K]`` (CPU tensors)."""
        outs = self(feats)
        b, _, h, w = feats.shape
        cell = self.cell_size(feats)
        cfg = self.test_cfg
        rng = cfg["post_center_range"]
        if rng is None:
            rng = [self.pc_range[0] - 10, self.pc_range[1] - 10, self.pc_range[2] - 10,
                   self.pc_range[3] + 10, self.pc_range[4] + 10, self.pc_range[5] + 10]
        rng = feats.new_tensor(rng)
        per_task = []
        for ti, (group, out) in enumerate(zip(self.groups, outs)):
            heat = torch.sigmoid(out["heatmap"].float())
            peak = F.max_pool2d(heat, 3, stride=1, padding=1)
            heat = heat * (heat == peak)
            k = min(int(cfg["max_per_task"]), heat[0].numel())
            scores, idx = heat.reshape(b, -1).topk(k, dim=1)  # [B, k]
            cls = idx // (h * w)
            pix = idx % (h * w)
            reg = torch.cat([out[n] for n in self.reg_names], dim=1).float().reshape(b, -1, h * w)
            reg = reg.gather(2, pix[:, None, :].expand(-1, reg.shape[1], -1)).transpose(1, 2)  # [B, k, D]
            cells = torch.stack([pix % w, pix // w], dim=-1)
            boxes = decode_boxes_from_grid(cells, reg, self.pc_range[:2], cell)
            labels = feats.new_tensor(group, dtype=torch.long)[cls]
            per_task.append((boxes, scores, labels, ti))
        results = []
        for i in range(b):  # loop over samples and tasks (few), never over boxes
            boxes_i, scores_i, labels_i = [], [], []
            for boxes, scores, labels, ti in per_task:
                bx, sc, lb = boxes[i], scores[i], labels[i]
                ok = (sc >= cfg["score_threshold"]) & (bx[:, :3] >= rng[:3]).all(1) & (bx[:, :3] <= rng[3:]).all(1)
                bx, sc, lb = bx[ok], sc[ok], lb[ok]
                keep = self._nms(bx, sc, ti)
                boxes_i.append(bx[keep])
                scores_i.append(sc[keep])
                labels_i.append(lb[keep])
            results.append(dict(boxes_3d=torch.cat(boxes_i).cpu(), scores_3d=torch.cat(scores_i).cpu(),
                                labels_3d=torch.cat(labels_i).cpu()))
        return results

    def _nms(self, boxes: torch.Tensor, scores: torch.Tensor, task: int) -> torch.Tensor:
        cfg = self.test_cfg
        kind = cfg["nms_type"]
        if kind is None or boxes.shape[0] == 0:
            return torch.arange(boxes.shape[0], device=boxes.device)[:cfg["post_max_size"]]
        if kind == "circle":
            radius = cfg["nms_radius"]
            radius = radius[task] if isinstance(radius, (list, tuple)) else radius
            return circle_nms(boxes, scores, float(radius), pre_max_size=cfg["pre_max_size"],
                              post_max_size=cfg["post_max_size"])
        if kind == "rotate":
            return nms_bev(boxes, scores, float(cfg["nms_iou_threshold"]), pre_max_size=cfg["pre_max_size"],
                           post_max_size=cfg["post_max_size"])
        raise ValueError(f"CenterHead.test_cfg.nms_type must be 'circle', 'rotate' or None, got {kind!r}")
