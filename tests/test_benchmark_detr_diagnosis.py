"""The 3DETR diagnosis: oracle queries sit at the GT centres, and a finished run's JSON gives its table back."""
import argparse
import json
import os
import sys

import torch

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, os.path.join(REPO, "tools"))
from benchmarks import detr_diagnosis  # noqa: E402

sys.path.pop(0)


class _Head:
    num_queries = 6


def test_oracle_queries_are_the_gt_centres_then_fps_points():
    g = torch.Generator().manual_seed(0)
    xyz = torch.rand(2, 40, 3, generator=g) * 4
    gt = [torch.tensor([[1.0, 2.0, 0.5, 1, 1, 1, 0], [3.0, 0.5, 1.0, 1, 1, 1, 0]]), torch.zeros(0, 7)]
    fps = detr_diagnosis.query_points(_Head(), xyz, gt, oracle=False)
    oracle = detr_diagnosis.query_points(_Head(), xyz, gt, oracle=True)
    assert fps.shape == oracle.shape == (2, 6, 3)
    assert torch.equal(oracle[0, :2], gt[0][:, :3])
    assert torch.equal(oracle[0, 2:], fps[0, 2:]) and torch.equal(oracle[1], fps[1])  # no GT: FPS only
    # every FPS query is an encoder point
    assert all(((xyz[b, None] - fps[b, :, None]).abs().sum(-1) == 0).any(-1).all() for b in range(2))


def test_table_from_a_finished_run(tmp_path):
    rec = dict(iter=100, seconds=60.0, **{k: 1.0 for k in detr_diagnosis.TERMS}, **{"mAP@0.25": 0.1, "mAP@0.5": 0.05,
               "matched_iou": 0.3, "gt_matched_iou>=0.25": 0.5, "matched_gt_class_prob": 0.2})
    path = tmp_path / "detr_diagnosis.json"
    path.write_text(json.dumps(dict(config="configs/3detr/3detr_simrooms_cpu.py", iters=100, seed=3, val_rooms=2,
                                    metric_upper_bound=1.0, runs=dict(fps=[rec], oracle=[rec]))))
    args = argparse.Namespace(from_json=str(path), no_write=True, threads=1, config="x", iters=1, seed=0)
    out = detr_diagnosis.run(args)
    assert set(out["runs"]) == {"fps", "oracle"} and args.config.endswith("3detr_simrooms_cpu.py")
    assert args.iters == 100 and args.seed == 3
