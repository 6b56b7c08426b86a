"""mIoU metric: hand-computed confusion, ignore index, batch splitting, absent classes, bad input."""
import numpy as np
import pytest
import torch

from lidar3d.registry import METRICS, build
from lidar3d.evaluation.seg_metric import SegMetric, confusion_matrix, iou_from_confusion


def test_confusion_and_iou_by_hand():
    gt = np.array([0, 0, 1, 1, 2, -1])
    pred = np.array([0, 1, 1, 1, 0, 2])
    conf = confusion_matrix(gt, pred, 3)
    assert conf.tolist() == [[1, 1, 0], [0, 2, 0], [1, 0, 0]]
    iou = iou_from_confusion(conf)
    # class 0: tp 1, fp 1 (gt 2 -> 0), fn 1 -> 1/3; class 1: tp 2, fp 1 -> 2/3; class 2: tp 0 -> 0
    np.testing.assert_allclose(iou, [1 / 3, 2 / 3, 0.0])


def test_metric_splits_batch_and_sums_over_samples():
    metric = build(dict(type="mIoU", classes=("floor", "wall", "chair")), METRICS)
    points = torch.tensor([[0, 0, 0, 0.]] * 3 + [[1, 0, 0, 0.]] * 2)
    batch = dict(points=points, pts_semantic_mask=torch.tensor([0, 1, -1, 1, 1]))
    preds = [dict(pts_semantic_mask=torch.tensor([0, 1, 2])), dict(pts_semantic_mask=np.array([1, 0]))]
    metric.process(preds, batch)
    out = metric.evaluate()
    # floor: tp 1, fp 1 -> 0.5 ; wall: tp 2, fn 1 -> 2/3 ; chair: never in gt nor pred (ignored point) -> nan
    assert out["IoU/floor"] == pytest.approx(0.5)
    assert out["IoU/wall"] == pytest.approx(2 / 3)
    assert "IoU/chair" not in out
    assert out["mIoU"] == pytest.approx((0.5 + 2 / 3) / 2)
    assert out["acc"] == pytest.approx(3 / 4)
    assert metric.results == []
    table = SegMetric(classes=("floor", "wall", "chair")).table(out)
    assert "| wall | 66.7 |" in table and "| chair | - |" in table


def test_perfect_prediction_is_one():
    metric = SegMetric(num_classes=4)
    gt = torch.randint(0, 4, (100,))
    metric.process([dict(pts_semantic_mask=gt.clone())], dict(pts_semantic_mask=gt))
    assert metric.evaluate()["mIoU"] == pytest.approx(1.0)


def test_bad_inputs_name_the_problem():
    metric = SegMetric(num_classes=2)
    with pytest.raises(ValueError, match="3 labelled points but 2"):
        metric.process([dict(pts_semantic_mask=[0, 1])], dict(pts_semantic_mask=torch.tensor([0, 1, 1])))
    with pytest.raises(ValueError, match="outside"):
        metric.process([dict(pts_semantic_mask=[0, 5])], dict(pts_semantic_mask=torch.tensor([0, 1])))
    with pytest.raises(ValueError, match="classes"):
        SegMetric()
