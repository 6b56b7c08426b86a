"""Shared machinery of the 2D-laser person detectors (DROW, DR-SPAAM): batch in, losses / detections out.

A subclass provides the network over a time window of scans:

* ``forward_sequence(scans [B, T, P], angles [P], centre_index [B, N]) -> dict`` with the last scan's
  ``cls_logits [B, N]`` and ``offsets [B, N, 2]`` (and ``boxes [B, N, 4]`` with a box head);
* ``step(scan [B, P], angles, centre_index [B, N], state) -> (dict, state)`` for streaming, where
  ``state`` is whatever the model carries between scans (None at the start).

This base class turns those into the runner's contract: ``loss(batch)`` (targets from ``gt_centers``,
BCE + L1/L2) and ``predict(batch)`` (votes -> NMS or voting grid -> ``dict(centers, scores)``).
Centres are every ``stride``-th beam (spatial subsampling, thesis table 6.3). With ``train_crop`` a
training sample only computes a contiguous run of ``train_crop`` centre beams (cutouts still read
the whole scan), centred with probability ``crop_person_prob`` on a random person: the network is
per-cutout and SPAAM's window is local, so this is exact away from the crop's two ends and makes
CPU training several times cheaper.

Pseudo-label training (thesis 5.4, ``lidar3d.selfsup``): a batch may carry per-beam ``cls_target [B, P]``
(1 / 0 / -1 ignore) and ``reg_mask [B, P]`` for its last scan, which replace the distance rule (offsets
still point to the nearest ``gt_centers``); ``cls_loss`` (a LOSSES config, e.g. ``PartiallyHuberizedBCE``)
replaces the classification BCE, and ``MixupClassification`` adds eq. 5.2's mixup term on the cutouts
(``loss_cls`` is then weighted 1 - w and ``loss_mixup`` w). ``loss(batch, terms='main' | 'mixup')``
computes one half of eq. 5.2's split update (see ``lidar3d.selfsup.split_update``).
"""
from __future__ import annotations

import math
from typing import Any, Dict, List, Optional

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from ...registry import LOSSES, build
from .cutout import centre_points, is_full_circle, make_cutouts, sanitize_ranges, subsample_index
from .cutout_net import THESIS_CHANNELS, CutoutNet
from .postprocess import postprocess as run_postprocess
from .targets import assign_targets, decode_offsets

DEFAULT_CUTOUT = dict(width=1.0, depth=1.0, num_points=56, mode="area", max_range=29.96, area_samples=4)
# Mean person box in the JRDB training set (thesis eq. 6.1).
MEAN_BOX_WIDTH, MEAN_BOX_LENGTH = 0.5, 0.9


class Laser2DDetector(nn.Module):
    """Base of DROW / DR-SPAAM; see the module docstring. Not registered itself."""

    def __init__(self, cutout: Optional[dict] = None, stride: int = 1, min_spacing_deg: Optional[float] = None,
                 channels=THESIS_CHANNELS,
                 fuse_after: int = 2, dropout: float = 0.5, box_head: bool = False,
                 pos_radius: float = 0.4, neg_radius: Optional[float] = None, reg_loss: str = "l1",
                 cls_weight: float = 1.0, reg_weight: float = 1.0, box_weight: float = 1.0,
                 yaw_weight: float = 0.2, postprocess: Optional[dict] = None,
                 train_crop: Optional[int] = None, crop_person_prob: float = 0.5,
                 cls_loss: Optional[dict] = None):
        super().__init__()
        unknown = set(cutout or {}) - set(DEFAULT_CUTOUT)
        if unknown:
            raise KeyError(f"unknown cutout config key(s) {sorted(unknown)}; accepted: {sorted(DEFAULT_CUTOUT)}")
        self.cutout_cfg = {**DEFAULT_CUTOUT, **(cutout or {})}
        if reg_loss not in ("l1", "l2"):
            raise ValueError(f"reg_loss must be 'l1' or 'l2', got {reg_loss!r}")
        self.stride = int(stride)
        self.min_spacing_deg = min_spacing_deg
        self.max_range = float(self.cutout_cfg["max_range"])
        self.net = CutoutNet(self.cutout_cfg["num_points"], channels, fuse_after, dropout, box_head)
        self.target_cfg = dict(pos_radius=pos_radius, neg_radius=neg_radius)
        self.reg_loss = reg_loss
        self.weights = dict(cls=cls_weight, reg=reg_weight, box=box_weight, yaw=yaw_weight)
        self.postprocess_cfg = dict(postprocess or dict(type="nms", radius=0.5, score_thresh=0.05))
        self.train_crop = train_crop
        self.crop_person_prob = crop_person_prob
        self.cls_loss = build(cls_loss, LOSSES) if cls_loss else None
        self._cutout_mix = None     # (lambda, batch permutation) while the mixup pass runs

    # ----------------------------------------------------------------- pieces used by subclasses
    def cutouts(self, scans: torch.Tensor, angles: torch.Tensor, centre_index: torch.Tensor,
                centre_ranges: Optional[torch.Tensor] = None) -> torch.Tensor:
        """``make_cutouts`` with this model's cutout config."""
        cut = make_cutouts(scans, angles, centre_index, centre_ranges, **self.cutout_cfg)
        if self._cutout_mix is not None:          # mixup of inputs across the batch (thesis eq. 5.2)
            lam, perm = self._cutout_mix
            cut = lam * cut + (1 - lam) * cut[perm]
        return cut

    def stride_for(self, angles: torch.Tensor) -> int:
        """Spatial stride on this angular grid: ``stride``, raised so that centre beams are at least
        ``min_spacing_deg`` apart when that is set (e.g. 0.5 keeps DROW's 0.5° grid and takes every
        2nd beam of JRDB's 0.33°), so one preset suits sensors of any resolution."""
        stride = self.stride
        if self.min_spacing_deg is not None and angles.shape[-1] > 1:
            spacing = math.degrees(float(angles[-1] - angles[0]) / (angles.shape[-1] - 1))
            stride = max(stride, int(math.ceil(self.min_spacing_deg / spacing - 1e-6)))
        return stride

    def centre_index(self, angles: torch.Tensor) -> torch.Tensor:
        """All centre beams at this model's spatial stride on the grid ``angles [P]``: ``[N]``."""
        return subsample_index(angles.shape[-1], self.stride_for(angles), angles.device)

    def is_circular(self, angles: torch.Tensor, centre_index: torch.Tensor) -> bool:
        """Whether the centre beams wrap around (360° scan, full strided grid)."""
        num, stride = angles.shape[-1], self.stride_for(angles)
        return (is_full_circle(angles) and num % stride == 0
                and centre_index.shape[-1] == num // stride
                and bool((centre_index[..., :1] == 0).all()))

    # ----------------------------------------------------------------------- batch helpers
    def _batch_inputs(self, batch: Dict[str, Any]):
        if "scans" not in batch or "scan_angles" not in batch:
            raise KeyError(f"{type(self).__name__} needs batch keys 'scans' [B, T, P] and 'scan_angles'; "
                           f"got {sorted(batch)}")
        scans = batch["scans"]
        if isinstance(scans, list):
            raise ValueError("the scans in a batch have different shapes; batch samples of one sensor only")
        scans = torch.as_tensor(scans, dtype=torch.float32)
        if scans.dim() == 2:
            scans = scans.unsqueeze(1)
        if scans.dim() != 3 or scans.shape[-1] == 0:
            raise ValueError(f"batch 'scans' must be [B, T, P] with P > 0, got {tuple(scans.shape)}")
        angles = batch["scan_angles"]
        angles = angles[0] if isinstance(angles, (list, tuple)) else torch.as_tensor(angles)
        angles = angles.to(scans.device, torch.float32)
        if angles.dim() == 2:
            angles = angles[0]
        return sanitize_ranges(scans, self.max_range), angles

    def _crop_index(self, scans: torch.Tensor, angles: torch.Tensor, gt_centers: List) -> torch.Tensor:
        """``[B, K]`` contiguous centre beams per sample (training crops)."""
        full = self.centre_index(angles)
        num, k = full.shape[0], min(int(self.train_crop), full.shape[0])
        circular = is_full_circle(angles)
        starts = []
        for b, gt in enumerate(gt_centers):  # one random draw per sample
            gt = torch.as_tensor(gt).reshape(-1, 2)
            if gt.shape[0] and float(torch.rand(())) < self.crop_person_prob:
                c = gt[int(torch.randint(gt.shape[0], ()))]
                ang = math.atan2(float(c[1]), float(c[0]))
                centre = int(torch.argmin((angles[full].cpu() - ang).abs()))
            else:
                centre = int(torch.randint(num, ()))
            start = centre - k // 2
            starts.append(start % num if circular else min(max(start, 0), num - k))
        offsets = torch.arange(k, device=scans.device)
        pos = (torch.tensor(starts, device=scans.device)[:, None] + offsets) % num
        return full[pos]

    # --------------------------------------------------------------------------- contract
    def forward(self, batch: Dict[str, Any], mode: str = "predict"):
        return self.loss(batch) if mode == "loss" else self.predict(batch)

    def _classification_loss(self, logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """Mean loss over entries with target >= 0 (soft targets allowed): BCE or ``cls_loss``."""
        valid = target >= 0
        if not bool(valid.any()):
            return logits.sum() * 0.0
        base = getattr(self.cls_loss, "base", None) if self._mixup_cfg() else self.cls_loss
        if base is not None:
            return base(logits[valid], target[valid])
        return F.binary_cross_entropy_with_logits(logits[valid], target[valid].to(logits.dtype))

    def _mixup_cfg(self):
        """(weight w, alpha) when ``cls_loss`` is a mixup loss, else None."""
        if self.cls_loss is not None and hasattr(self.cls_loss, "alpha") and hasattr(self.cls_loss, "weight"):
            return float(self.cls_loss.weight), float(self.cls_loss.alpha)
        return None

    def _override_targets(self, batch: Dict[str, Any], index: torch.Tensor, tgt: Dict[str, torch.Tensor]):
        """Per-beam pseudo-label targets of the batch at the centre beams ``index [B, N]``: (cls, reg mask)."""
        cls = torch.as_tensor(batch["cls_target"]).to(index.device).reshape(index.shape[0], -1)
        cls = torch.gather(cls, 1, index).to(tgt["cls"].dtype)
        if "reg_mask" in batch:
            reg = torch.as_tensor(batch["reg_mask"]).to(index.device).reshape(index.shape[0], -1)
            reg = torch.gather(reg.bool(), 1, index)
        else:
            reg = cls > 0
        return cls, reg

    def loss(self, batch: Dict[str, Any], terms: str = "all") -> Dict[str, torch.Tensor]:
        if terms not in ("all", "main", "mixup"):
            raise ValueError(f"loss terms must be 'all', 'main' or 'mixup', got {terms!r}")
        scans, angles = self._batch_inputs(batch)
        device = next(self.parameters()).device
        scans, angles = scans.to(device), angles.to(device)
        if "gt_centers" not in batch:
            raise KeyError(f"{type(self).__name__}.loss needs batch key 'gt_centers' (list of [M, 2] person "
                           f"centres); got {sorted(batch)}")
        gt_centers = list(batch["gt_centers"])
        if self.train_crop and self.training:
            index = self._crop_index(scans, angles, gt_centers)
        else:
            index = self.centre_index(angles).expand(scans.shape[0], -1)
        ranges = torch.gather(scans[:, -1], 1, index)
        mix = self._mixup_cfg()
        if terms == "mixup" and mix is None:
            raise ValueError("loss(terms='mixup') needs cls_loss=dict(type='MixupClassification', ...)")
        out = self.forward_sequence(scans, angles, index) if terms != "mixup" else None
        gt_boxes = None
        if self.net.box_head is not None and "gt_boxes_bev" in batch:
            gt_boxes = [torch.as_tensor(b).reshape(-1, 5)[:, 2:5] for b in batch["gt_boxes_bev"]]
        tgt = assign_targets(ranges, angles[index], gt_centers, self.max_range, gt_boxes=gt_boxes, **self.target_cfg)
        pos = tgt["cls"] > 0
        reg_on = pos
        if "cls_target" in batch:
            tgt["cls"], reg_on = self._override_targets(batch, index, tgt)
            pos = tgt["cls"] > 0
        losses: Dict[str, torch.Tensor] = {}
        if mix is not None and terms != "main":
            losses["loss_mixup"] = mix[0] * self.weights["cls"] * self._mixup_term(scans, angles, index, tgt["cls"], mix[1])
        if terms == "mixup":
            return losses
        loss_cls = self._classification_loss(out["cls_logits"], tgt["cls"])
        if mix is not None:
            loss_cls = (1 - mix[0]) * loss_cls
        err = out["offsets"] - tgt["offsets"]
        err = err.abs() if self.reg_loss == "l1" else err.pow(2)
        loss_reg = (err.sum(-1) * reg_on).sum() / reg_on.sum().clamp(min=1)
        npos = pos.sum().clamp(min=1)
        losses.update(loss_cls=self.weights["cls"] * loss_cls, loss_reg=self.weights["reg"] * loss_reg,
                      num_pos=pos.sum().float().detach())
        if gt_boxes is not None:
            size = tgt["boxes"][..., :2].clamp(min=1e-3)
            yaw = tgt["boxes"][..., 2] - angles[index]
            t = torch.stack([torch.log(size[..., 0] / MEAN_BOX_WIDTH), torch.log(size[..., 1] / MEAN_BOX_LENGTH),
                             torch.sin(yaw), torch.cos(yaw)], dim=-1)
            e = (out["boxes"] - t).pow(2)
            loss_box = ((e[..., :2].sum(-1) + self.weights["yaw"] * e[..., 2:].sum(-1)) * pos).sum() / npos
            losses["loss_box"] = self.weights["box"] * loss_box
        return losses

    def _mixup_term(self, scans, angles, index, cls_target, alpha: float) -> torch.Tensor:
        """Classification loss on cutouts mixed across the batch, targets mixed alike (eq. 5.2's l_mixup);
        entries count where both mixed targets are labelled. A batch of one mixes with itself."""
        lam = float(torch.distributions.Beta(alpha, alpha).sample())
        perm = torch.randperm(scans.shape[0]).to(scans.device)
        self._cutout_mix = (lam, perm)
        try:
            logits = self.forward_sequence(scans, angles, index)["cls_logits"]
        finally:
            self._cutout_mix = None
        both = (cls_target >= 0) & (cls_target[perm] >= 0)
        mixed = lam * cls_target + (1 - lam) * cls_target[perm]
        return self._classification_loss(logits, torch.where(both, mixed, torch.full_like(mixed, -1.0)))

    def votes(self, out: Dict[str, torch.Tensor], ranges: torch.Tensor, angles: torch.Tensor):
        """Network outputs at centre beams (``ranges``/``angles [..., N]``) -> voted centres, scores."""
        points = centre_points(ranges, angles)
        centres = decode_offsets(out["offsets"], points, angles)
        scores = torch.sigmoid(out["cls_logits"])
        scores = torch.where(ranges >= self.max_range, torch.zeros_like(scores), scores)
        return centres, scores

    def detections(self, out: Dict[str, torch.Tensor], ranges: torch.Tensor, angles: torch.Tensor,
                   with_assignment: bool = False) -> List[Dict[str, Any]]:
        """Per-sample detections from the outputs at centre beams ``ranges``/``angles [B, N]``."""
        centres, scores = self.votes(out, ranges, angles)
        results = []
        for b in range(centres.shape[0]):  # one post-processing per sample of the batch
            c, s, assign = run_postprocess(centres[b], scores[b], self.postprocess_cfg)
            res = dict(centers=c.detach().cpu().numpy().astype(np.float32),
                       scores=s.detach().cpu().numpy().astype(np.float32))
            if "boxes" in out:
                res["boxes"] = self._boxes_for(out["boxes"][b], angles[b] if angles.dim() > 1 else angles,
                                               c, assign, s.shape[0])
            if with_assignment:
                res["assignment"] = assign.cpu().numpy()
            results.append(res)
        return results

    def _boxes_for(self, boxes: torch.Tensor, angles: torch.Tensor, centres: torch.Tensor,
                   assignment: torch.Tensor, k: int) -> np.ndarray:
        """BEV boxes ``[K, 5]`` (x, y, w, l, yaw): box regression of the best vote of each detection."""
        w = MEAN_BOX_WIDTH * torch.exp(boxes[:, 0])
        l = MEAN_BOX_LENGTH * torch.exp(boxes[:, 1])
        yaw = torch.atan2(boxes[:, 2], boxes[:, 3]) + angles
        out = torch.zeros(k, 5, device=boxes.device)
        out[:, :2] = centres
        if k:
            first = torch.full((k,), -1, dtype=torch.long, device=boxes.device)
            idx = torch.nonzero(assignment >= 0).squeeze(1)
            first.scatter_reduce_(0, assignment[idx], idx, reduce="amax", include_self=True)
            ok = first >= 0
            out[ok, 2], out[ok, 3], out[ok, 4] = w[first[ok]], l[first[ok]], yaw[first[ok]]
        return out.detach().cpu().numpy().astype(np.float32)

    @torch.no_grad()
    def predict(self, batch: Dict[str, Any]) -> List[Dict[str, Any]]:
        scans, angles = self._batch_inputs(batch)
        device = next(self.parameters()).device
        scans, angles = scans.to(device), angles.to(device)
        index = self.centre_index(angles).expand(scans.shape[0], -1)
        out = self.forward_sequence(scans, angles, index)
        ranges = torch.gather(scans[:, -1], 1, index)
        return self.detections(out, ranges, angles[index])

    # ------------------------------------------------------------------------- to implement
    def forward_sequence(self, scans: torch.Tensor, angles: torch.Tensor, centre_index: torch.Tensor):
        raise NotImplementedError

    def step(self, scan: torch.Tensor, angles: torch.Tensor, centre_index: torch.Tensor, state=None):
        raise NotImplementedError

    def num_centres(self, angles: torch.Tensor) -> int:
        return len(range(0, angles.shape[-1], self.stride_for(angles)))

    def flops_per_scan(self, angles: torch.Tensor) -> Dict[str, float]:
        """Network FLOPs for one streaming step on the grid ``angles [P]`` (convs, fusion, heads)."""
        n = self.num_centres(angles)
        per = self.net.flops_per_cutout()
        return {k: float(v * n) for k, v in per.items()}
