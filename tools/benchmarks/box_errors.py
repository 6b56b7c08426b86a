"""Where a detector's AP goes: per class, how well its boxes sit on the ground truth they find.

    python tools/benchmark.py box_errors --config CFG.py --checkpoint CKPT.pth [--split test] [--every 1]
                                         [--score 0.2]

For each ground-truth box, the predicted box of the same class (score >= ``--score``) with the highest
BEV IoU is its match, if that IoU is at least 0.1. Per class: the ground truth found so, the median
BEV IoU of the matches, the centre error in the ground plane (median and 75th percentile, m), the
signed median length / width / height errors (m) and the median absolute yaw error (rad); and the
fraction of the class's ground truth whose match reaches BEV IoU 0.5, as predicted and with the
prediction's yaw replaced by the ground truth's (an oracle for heading). A class whose matches have
small size errors but a centre error near the box size is limited by where its boxes are placed, not
by what they are; one that gains much from the oracle heading loses its AP to yaw.
"""
from __future__ import annotations

import os
import sys
from typing import Dict, List

import numpy as np
import torch

from .common import REPO, markdown_table, write_section


def add_arguments(parser):
    parser.add_argument("--config", required=True)
    parser.add_argument("--checkpoint", required=True)
    parser.add_argument("--split", default="test", choices=["val", "test"])
    parser.add_argument("--every", type=int, default=1, help="use every N-th sample")
    parser.add_argument("--score", type=float, default=0.2, help="predictions below this score are left out")


def match_errors(gt_boxes: torch.Tensor, gt_labels: torch.Tensor, boxes: torch.Tensor, labels: torch.Tensor,
                 scores: torch.Tensor, num_classes: int, score: float) -> Dict[int, List[List[float]]]:
    """Class -> one ``[IoU, centre error, dl, dw, dh, |dyaw|, IoU with the GT yaw]`` per ground-truth box
    with a match (the last: the match's BEV IoU had it the ground truth's yaw)."""
    from lidar3d.ops.boxes import box_iou_bev

    out: Dict[int, List[List[float]]] = {c: [] for c in range(num_classes)}
    for c in range(num_classes):
        g = gt_boxes[gt_labels == c][:, :7].double()
        q = boxes[(labels == c) & (scores >= score)][:, :7].double()
        if len(g) == 0 or len(q) == 0:
            continue
        iou = box_iou_bev(g, q)
        best_iou, best = iou.max(1)
        for k in torch.nonzero(best_iou >= 0.1).flatten().tolist():
            d = q[best[k]] - g[k]
            yaw = torch.atan2(torch.sin(d[6]), torch.cos(d[6])).abs()
            turned = q[best[k]].clone()
            turned[6] = g[k, 6]
            iou_gt_yaw = box_iou_bev(g[k:k + 1], turned[None])[0, 0]
            out[c].append([float(best_iou[k]), float(torch.hypot(d[0], d[1])), float(d[3]), float(d[4]), float(d[5]),
                           float(yaw), float(iou_gt_yaw)])
    return out


def class_rows(names, found: Dict[int, List[List[float]]], num_gt: Dict[int, int]) -> List[dict]:
    rows = []
    for c, name in enumerate(names):
        a = np.array(found[c]).reshape(-1, 7)
        row = {"class": name, "GT": num_gt[c], "found": len(a)}
        if len(a):
            row.update({"median IoU": float(np.median(a[:, 0])),
                        "IoU >= 0.5": float((a[:, 0] >= 0.5).sum() / max(1, num_gt[c])),
                        "IoU >= 0.5 with GT yaw": float((a[:, 6] >= 0.5).sum() / max(1, num_gt[c])),
                        "centre err m": float(np.median(a[:, 1])),
                        "centre err p75 m": float(np.percentile(a[:, 1], 75)), "dl m": float(np.median(a[:, 2])),
                        "dw m": float(np.median(a[:, 3])), "dh m": float(np.median(a[:, 4])),
                        "abs dyaw rad": float(np.median(a[:, 5]))})
        rows.append(row)
    return rows


def run(args):
    from lidar3d.config import Config
    from lidar3d.datasets.collate import collate
    from lidar3d.engine.checkpoint import load_model_weights
    from lidar3d.registry import DATASETS, MODELS, build

    cfg = Config.fromfile(args.config if os.path.isabs(args.config) else os.path.join(REPO, args.config)).to_dict()
    model = build(cfg["model"], MODELS).eval()
    load_model_weights(model, args.checkpoint, strict=True)
    dataset = build(cfg[f"{args.split}_dataloader"]["dataset"], DATASETS)
    names = list(getattr(dataset, "CLASSES", None) or cfg["model"]["class_names"])
    found = {c: [] for c in range(len(names))}
    num_gt = {c: 0 for c in range(len(names))}
    for i in range(0, len(dataset), max(1, args.every)):
        sample = dataset[i]
        with torch.no_grad():
            pred = model.predict(collate([sample]))[0]
        gt_boxes, gt_labels = torch.as_tensor(sample["gt_boxes"]), torch.as_tensor(sample["gt_labels"])
        for c in num_gt:
            num_gt[c] += int((gt_labels == c).sum())
        for c, v in match_errors(gt_boxes, gt_labels, pred["boxes_3d"], pred["labels_3d"], pred["scores_3d"],
                                 len(names), args.score).items():
            found[c] += v
    rows = class_rows(names, found, num_gt)
    for row in rows:
        print(row, flush=True)
    if not args.no_write:
        body = (f"`{os.path.basename(args.config)}` with `{os.path.relpath(args.checkpoint, REPO)}`, {args.split} split"
                + (f", every {args.every}th sample" if args.every > 1 else "")
                + f". A ground-truth box is found when a prediction of its class (score >= {args.score:g}) overlaps "
                "it with BEV IoU >= 0.1; the best such prediction is its match. Errors are prediction minus "
                "ground truth over the matches: centre in the ground plane, signed size medians, absolute yaw. "
                "`IoU >= 0.5`: the fraction of the class's ground truth whose match reaches BEV IoU 0.5; `with GT "
                "yaw`: the same with each match turned to its ground truth's yaw.\n\n"
                + markdown_table(rows))
        write_section("Box errors of a trained detector (tools/benchmarks/box_errors.py)", body,
                      "python tools/benchmark.py box_errors " + " ".join(sys.argv[2:]))
    return dict(rows=rows)
