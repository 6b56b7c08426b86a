"""Box errors: each ground truth is matched to its best same-class prediction, and the errors are signed."""
import math

import torch

from _benchmark_args import load

box_errors = load("box_errors")


def test_match_errors_take_the_best_same_class_prediction_above_the_score():
    gt = torch.tensor([[0.0, 0, 0, 4, 2, 1.5, 0], [10.0, 0, 0, 0.6, 0.6, 1.7, 0]])
    gl = torch.tensor([0, 1])
    boxes = torch.tensor([[0.3, 0.4, 0, 4.2, 2, 1.5, 0.1],     # the car, 0.5 m off, 0.2 m long
                          [0.0, 0, 0, 4, 2, 1.5, 0],            # exact car but scored too low
                          [10.0, 0, 0, 0.6, 0.6, 1.7, math.pi / 2],   # the pedestrian, turned
                          [10.0, 0, 0, 0.6, 0.6, 1.7, 0]])      # exact, but labelled car
    labels = torch.tensor([0, 0, 1, 0])
    scores = torch.tensor([0.9, 0.1, 0.8, 0.7])
    out = box_errors.match_errors(gt, gl, boxes, labels, scores, num_classes=2, score=0.2)
    (iou, centre, dl, dw, dh, yaw, iou_gt_yaw), = out[0]
    assert abs(centre - 0.5) < 1e-6 and abs(dl - 0.2) < 1e-6 and dw == 0 and dh == 0 and abs(yaw - 0.1) < 1e-6
    assert 0.1 < iou < 1 and 0.1 < iou_gt_yaw < 1 and iou_gt_yaw != iou
    (iou, centre, *_, yaw, iou_gt_yaw), = out[1]
    assert abs(iou - 1) < 1e-6 and centre == 0 and abs(yaw - math.pi / 2) < 1e-6 and abs(iou_gt_yaw - 1) < 1e-6
    rows = box_errors.class_rows(["car", "pedestrian"], out, {0: 1, 1: 1})
    assert rows[0]["found"] == 1 and abs(rows[0]["centre err m"] - 0.5) < 1e-6
    assert rows[1]["IoU >= 0.5"] == 1.0 and rows[1]["IoU >= 0.5 with GT yaw"] == 1.0
    empty = box_errors.match_errors(gt, gl, boxes[:0], labels[:0], scores[:0], num_classes=2, score=0.2)
    assert box_errors.class_rows(["car", "pedestrian"], empty, {0: 1, 1: 1})[1] == \
        {"class": "pedestrian", "GT": 1, "found": 0}


def test_run_scores_a_checkpoint_on_a_few_frames(tmp_path):
    import os
    from _benchmark_args import parse
    from lidar3d.config import Config
    from lidar3d.registry import MODELS, build

    config = "configs/centerpoint/centerpoint_voxelnet_sim3d_jrdb_cpu.py"
    torch.manual_seed(0)
    model = build(Config.fromfile(os.path.join(box_errors.REPO, config)).to_dict()["model"], MODELS)
    ckpt = tmp_path / "untrained.pth"
    torch.save({"state_dict": model.state_dict()}, ckpt)
    args = parse(box_errors, ["--config", config, "--checkpoint", str(ckpt), "--split", "val", "--every", "100",
                              "--score", "0.0"])
    rows = box_errors.run(args)["rows"]
    assert [r["class"] for r in rows] == ["pedestrian"] and rows[0]["GT"] > 0 and rows[0]["found"] <= rows[0]["GT"]
