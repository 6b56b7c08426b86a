"""3DETR, slow or broken? FPS queries against queries at the true object centres, per-term losses, matcher.

    python tools/benchmark.py detr_diagnosis [--config configs/3detr/3detr_simrooms_cpu.py]
        [--iters 600] [--eval-every 200] [--queries fps,oracle] [--val-rooms 20] [--from-json PATH]

The same model is trained from the same initialisation and the same room order twice: once with its
farthest-point-sampled queries (3DETR), once with the first queries placed at the ground-truth box
centres (the rest FPS points), in training and in evaluation. The oracle takes the query localisation
away and leaves everything after it: decoder, box heads, matcher, set loss and metric. An oracle run
that climbs fast while the FPS run stays low says the model is slow (queries must first learn to move to
objects, 3DETR's known long schedule); an oracle run that stays low says something after the queries is
broken.

Per evaluation: val mAP@0.25 / 0.5 (``ScanNetDetMetric``), each training loss term (mean since the last
evaluation), and the last decoder layer's matches on the val rooms: mean IoU of a matched box with its
GT, the fraction of GT boxes matched with IoU >= 0.25, and the mean probability of the GT class at the
matched query. The metric's upper bound (the GT boxes as predictions) is checked first and must be 1.
"""
from __future__ import annotations

import json
import math
import os
import statistics
import time
from typing import Dict, List

from benchmarks.common import REPO, write_section

from lidar3d.utils import strict_json

TERMS = ("loss_cls", "loss_center", "loss_size", "loss_giou")


def add_arguments(p) -> None:
    p.add_argument("--config", default="configs/3detr/3detr_simrooms_cpu.py")
    p.add_argument("--iters", type=int, default=600)
    p.add_argument("--eval-every", type=int, default=200)
    p.add_argument("--queries", default="fps,oracle", help="comma list of fps, oracle")
    p.add_argument("--val-rooms", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="work_dirs/detr_diagnosis", help="JSON results per query mode")
    p.add_argument("--from-json", default="", help="write the table of a finished run's detr_diagnosis.json")


def query_points(head, xyz, gt_boxes, oracle: bool):
    """``[B, Q, 3]``: FPS over the encoder points, the first ones replaced by GT centres when ``oracle``."""
    import torch
    from lidar3d.ops import farthest_point_sample

    b, m, _ = xyz.shape
    q = min(head.num_queries, m)
    batch = torch.arange(b, device=xyz.device).repeat_interleave(m)
    idx = farthest_point_sample(xyz.reshape(b * m, 3), batch, q).view(b, q) - (torch.arange(b, device=xyz.device) * m)[:, None]
    query = xyz.gather(1, idx[..., None].expand(b, q, 3)).clone()
    if oracle:
        for i, g in enumerate(gt_boxes):
            n = min(int(g.shape[0]), q)
            query[i, :n] = torch.as_tensor(g, dtype=xyz.dtype)[:n, :3]
    return query


def metric_upper_bound(dataset, class_names, rooms) -> float:
    """mAP@0.25 of the GT boxes given as predictions (score 1): 1.0 unless the metric or the labels are wrong."""
    import torch
    from lidar3d.datasets.collate import collate
    from lidar3d.evaluation.scannet_det_metric import ScanNetDetMetric

    metric = ScanNetDetMetric(class_names, (0.25, 0.5))
    for i in rooms:
        batch = collate([dataset[i]])
        g, lab = batch["gt_boxes"][0], batch["gt_labels"][0]
        metric.process([dict(boxes_3d=g, scores_3d=torch.ones(len(g)), labels_3d=lab)], batch)
    return metric.evaluate()["mAP_axis_aligned@0.25"]


def evaluate(model, val, class_names, oracle: bool) -> Dict[str, float]:
    import torch
    from lidar3d.datasets.collate import collate
    from lidar3d.evaluation.scannet_det_metric import ScanNetDetMetric
    from lidar3d.ops.boxes import axis_aligned_iou_3d

    model.eval()
    metric = ScanNetDetMetric(class_names, (0.25, 0.5))
    ious, probs, num_gt = [], [], 0
    with torch.no_grad():
        for i in range(0, len(val), 4):
            batch = collate(val[i:i + 4])
            xyz, feats = model.encode(batch)
            gt = [torch.as_tensor(g, dtype=torch.float32) for g in batch["gt_boxes"]]
            labels = [torch.as_tensor(x).long() for x in batch["gt_labels"]]
            query = query_points(model.head, xyz, gt, oracle)
            metric.process(model.head.predict(xyz, feats, query_xyz=query,
                                              points=batch["points"][:, :4]), batch)
            last = model.head(xyz, feats, query)["layers"][-1]
            p = last["logits"].softmax(-1)
            for b, (qi, gi) in enumerate(model.head.matcher(p, last["boxes"], gt, labels)):
                num_gt += int(gt[b].shape[0])
                if len(qi):
                    ious.append(axis_aligned_iou_3d(last["boxes"][b, qi, :6], gt[b][gi, :6], pairwise=False))
                    probs.append(p[b, qi, labels[b][gi]])
    model.train()
    out = metric.evaluate()
    iou = torch.cat(ious) if ious else torch.zeros(0)
    return {"mAP@0.25": out["mAP_axis_aligned@0.25"], "mAP@0.5": out["mAP_axis_aligned@0.5"],
            "matched_iou": float(iou.mean()) if len(iou) else float("nan"),
            "gt_matched_iou>=0.25": float((iou >= 0.25).sum()) / max(num_gt, 1),
            "matched_gt_class_prob": float(torch.cat(probs).mean()) if probs else float("nan")}


def train_one(cfg, oracle: bool, iters: int, eval_every: int, val, train_set, seed: int) -> List[dict]:
    import torch
    from lidar3d.datasets.collate import collate
    from lidar3d.registry import MODELS, build

    torch.manual_seed(seed)
    model = build(cfg.model.to_dict() if hasattr(cfg.model, "to_dict") else dict(cfg.model), MODELS)
    opt_cfg = dict(cfg.optimizer)
    opt = torch.optim.AdamW(model.parameters(), lr=float(opt_cfg.get("lr", 5e-4)),
                            weight_decay=float(opt_cfg.get("weight_decay", 0.1)))
    warm = max(1, iters // 20)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda it: min(1.0, 0.01 + 0.99 * it / warm) * (
        0.01 + 0.99 * 0.5 * (1 + math.cos(math.pi * min(it, iters) / iters))))
    clip = (cfg.get("grad_clip") or {}).get("max_norm")
    bsz = int(cfg.train_dataloader.batch_size)
    order = torch.randperm(len(train_set) * (iters * bsz // len(train_set) + 1), generator=torch.Generator().manual_seed(seed))
    class_names = list(cfg.model.class_names)
    curve, terms, t0 = [], {k: [] for k in TERMS}, time.time()
    for it in range(1, iters + 1):
        rows = [int(order[(it - 1) * bsz + j]) % len(train_set) for j in range(bsz)]
        batch = collate([train_set[r] for r in rows])
        xyz, feats = model.encode(batch)
        gt = [torch.as_tensor(g, dtype=torch.float32) for g in batch["gt_boxes"]]
        losses = model.head.loss(xyz, feats, gt, batch["gt_labels"], query_xyz=query_points(model.head, xyz, gt, oracle))
        loss = sum(v for k, v in losses.items() if k.startswith("loss"))
        opt.zero_grad()
        loss.backward()
        if clip:
            torch.nn.utils.clip_grad_norm_(model.parameters(), float(clip))
        opt.step()
        sched.step()
        for k in TERMS:
            terms[k].append(float(losses[k]))
        if it % eval_every == 0 or it == iters:
            rec = dict(iter=it, seconds=round(time.time() - t0, 1),
                       **{k: statistics.mean(v) for k, v in terms.items() if v}, **evaluate(model, val, class_names, oracle))
            curve.append(rec)
            terms = {k: [] for k in TERMS}
            print("detr_diagnosis", "oracle" if oracle else "fps", strict_json.dumps(rec), flush=True)
    return curve


class _Cached:
    """Generate each synthetic room once."""

    def __init__(self, dataset):
        self.dataset, self.cache = dataset, {}

    def __len__(self):
        return len(self.dataset)

    def __getitem__(self, i):
        if i not in self.cache:
            self.cache[i] = self.dataset[i]
        return self.cache[i]


def run(args) -> dict:
    if args.from_json:
        with open(args.from_json) as f:
            out = json.load(f)
        args.config, args.iters, args.seed = out["config"], out["iters"], out.get("seed", args.seed)
        return _write(out, args)
    from lidar3d.config import Config
    from lidar3d.registry import DATASETS, build

    cfg = Config.fromfile(os.path.join(REPO, args.config))
    train_set = _Cached(build(dict(cfg.train_dataloader.dataset), DATASETS))
    val_set = build(dict(cfg.val_dataloader.dataset), DATASETS)
    rooms = list(range(min(args.val_rooms, len(val_set))))
    val = [val_set[i] for i in rooms]
    class_names = list(cfg.model.class_names)
    bound = metric_upper_bound(val_set, class_names, rooms)
    if not bound > 0.999:
        raise SystemExit(f"detr_diagnosis: GT boxes as predictions score mAP@0.25 = {bound:.3f}, not 1: "
                         "the metric or the labels are wrong")
    out = dict(config=args.config, iters=args.iters, seed=args.seed, val_rooms=len(val), metric_upper_bound=bound, runs={})
    os.makedirs(os.path.join(REPO, args.out), exist_ok=True)
    for mode in args.queries.split(","):
        if mode not in ("fps", "oracle"):
            raise SystemExit(f"detr_diagnosis: unknown query mode {mode!r} (fps, oracle)")
        out["runs"][mode] = train_one(cfg, mode == "oracle", args.iters, args.eval_every, val, train_set, args.seed)
        with open(os.path.join(REPO, args.out, "detr_diagnosis.json"), "w") as f:
            strict_json.dump(out, f, indent=1)
    return _write(out, args)


def _write(out: dict, args) -> dict:
    """The section "3DETR: slow or broken (oracle queries)" of docs/benchmarks.md from a run's results."""
    cols = ["queries", "iter", "train min", "val mAP@0.25", "val mAP@0.5", "matched IoU", "GT matched IoU >= 0.25",
            "p(GT class) matched", *TERMS]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for mode, curve in out["runs"].items():
        for r in curve:
            cells = [mode, str(r["iter"]), f"{r['seconds'] / 60:.0f}", f"{100 * r['mAP@0.25']:.1f}",
                     f"{100 * r['mAP@0.5']:.1f}", f"{r['matched_iou']:.3f}", f"{r['gt_matched_iou>=0.25']:.3f}",
                     f"{r['matched_gt_class_prob']:.3f}", *[f"{r.get(k, float('nan')):.3f}" for k in TERMS]]
            lines.append("| " + " | ".join(cells) + " |")
    body = (f"`{args.config}`, seed {args.seed}, {args.iters} iterations (warm-up + cosine AdamW), "
            f"{out['val_rooms']} SimRooms val rooms. *oracle*: the first queries sit at the GT box centres, in training "
            "and evaluation; *fps*: 3DETR's farthest-point queries. Loss terms: mean over the iterations since "
            "the previous row (weighted as in the config). GT boxes as predictions score "
            f"mAP@0.25 = {out['metric_upper_bound']:.3f}.\n\n" + "\n".join(lines) + "\n")
    if not args.no_write:
        write_section("3DETR: slow or broken (oracle queries)", body,
                      f"python tools/benchmark.py detr_diagnosis --config {args.config} --iters {args.iters} "
                      f"--threads {args.threads}")
    return out
