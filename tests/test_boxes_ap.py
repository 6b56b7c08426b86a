"""BoxAP metric: perfect, empty, duplicate and hand-computed cases."""
import numpy as np
import pytest
import torch

from lidar3d.evaluation.box_ap import BoxAP, average_precision, match_detections

GT = torch.tensor([[0.0, 0, 0, 2, 1, 1, 0], [5.0, 0, 0, 2, 1, 1, 0.5], [0.0, 6, 0, 1, 1, 2, 0]])
LAB = torch.tensor([0, 0, 1])


def run(preds, gts=((GT, LAB),), **kw):
    m = BoxAP(class_names=["car", "person"], iou_thresholds=(0.5, 0.7), **kw)
    batch = dict(gt_boxes=[g for g, _ in gts], gt_labels=[lab for _, lab in gts])
    m.process(preds, batch)
    return m.evaluate()


def test_perfect_and_empty():
    out = run([dict(boxes_3d=GT, scores_3d=torch.tensor([0.9, 0.8, 0.7]), labels_3d=LAB)])
    assert out["mAP_bev@0.5"] == pytest.approx(1.0) and out["AP_person@0.7"] == pytest.approx(1.0)
    out = run([dict(boxes_3d=torch.zeros(0, 7), scores_3d=torch.zeros(0), labels_3d=torch.zeros(0, dtype=torch.long))])
    assert out["mAP_bev@0.5"] == 0.0


def test_wrong_class_duplicates_and_order():
    # car 0 found twice (second is a duplicate FP, scored higher than the TP on car 1), car 1 found,
    # person predicted as car (FP for car, miss for person)
    boxes = torch.stack([GT[0], GT[0], GT[1], GT[2]])
    out = run([dict(boxes_3d=boxes, scores_3d=torch.tensor([0.9, 0.8, 0.7, 0.6]), labels_3d=torch.tensor([0, 0, 0, 0]))])
    # car ranking: TP, FP, TP, FP -> precision 1, .5, .667, .5 at recall .5, .5, 1, 1 -> AP = .5 + .5 * .667
    assert out["AP_car@0.5"] == pytest.approx(0.5 + 0.5 * 2 / 3)
    assert out["AP_person@0.5"] == 0.0
    assert out["mAP_bev@0.5"] == pytest.approx((0.5 + 0.5 * 2 / 3) / 2)


def test_iou_threshold_and_3d():
    shifted = GT.clone()
    shifted[:, 0] += 0.4 * torch.cos(GT[:, 6])  # along each box's own x: BEV IoU 1.6/2.4 = 0.667
    shifted[:, 1] += 0.4 * torch.sin(GT[:, 6])
    out = run([dict(boxes_3d=shifted[:2], scores_3d=torch.tensor([0.9, 0.8]), labels_3d=LAB[:2])])
    assert out["AP_car@0.5"] == pytest.approx(1.0) and out["AP_car@0.7"] == 0.0
    lifted = GT.clone()
    lifted[:, 2] += 0.6  # BEV identical, 3D IoU of the cars 0.4/1.6 = 0.25
    out = run([dict(boxes_3d=lifted, scores_3d=torch.tensor([0.9, 0.8, 0.7]), labels_3d=LAB)], iou_type="3d")
    assert out["AP_car@0.5"] == 0.0 and out["AP_person@0.5"] == pytest.approx(1.0)  # person: 1.4/2.6 = 0.54
    out = run([dict(boxes_3d=lifted, scores_3d=torch.tensor([0.9, 0.8, 0.7]), labels_3d=LAB)], iou_type="bev")
    assert out["mAP_bev@0.5"] == pytest.approx(1.0)


def test_helpers_and_errors():
    assert np.isnan(average_precision(np.zeros(0, bool), np.zeros(0), 0))
    tp = match_detections(np.array([[0.9, 0.0], [0.8, 0.1], [0.0, 0.6]]), np.array([0.5, 0.9, 0.1]), 0.5)
    assert tp.tolist() == [False, True, True]  # the higher-scoring second detection claims GT 0
    with pytest.raises(KeyError, match="iou_type"):
        BoxAP(["car"], iou_type="nope")
    with pytest.raises(KeyError, match="scores_3d"):
        run([dict(boxes_3d=GT, labels_3d=LAB)])


def test_min_gt_points_ignores_sparse_boxes_like_voc_difficult():
    # a false positive in empty space (score 0.95), a detection on car 0 (3 points: ignored at
    # min_gt_points=5) and one on car 1 (40 points); the person (50 points) is missed.
    boxes = torch.stack([torch.tensor([20.0, 20, 0, 2, 1, 1, 0]), GT[0], GT[1]])
    pred = [dict(boxes_3d=boxes, scores_3d=torch.tensor([0.95, 0.9, 0.8]), labels_3d=torch.tensor([0, 0, 0]))]
    meta = [dict(num_lidar_points=np.array([3, 40, 50]))]
    plain = run(pred)                                   # FP, TP, TP over 2 GT: precision 2/3 at both recalls
    assert plain["AP_car@0.5"] == pytest.approx(2 / 3)
    m = BoxAP(class_names=["car", "person"], iou_thresholds=(0.5,), min_gt_points=5)
    m.process(pred, dict(gt_boxes=[GT], gt_labels=[LAB], meta=meta))
    out = m.evaluate()                                   # car 0's detection drops out: FP, TP over 1 GT
    assert out["AP_car@0.5"] == pytest.approx(0.5) and out["AP_person@0.5"] == 0.0
    m = BoxAP(class_names=["car", "person"], iou_thresholds=(0.5,), min_gt_points=50)
    m.process(pred, dict(gt_boxes=[GT], gt_labels=[LAB], meta=meta))
    out = m.evaluate()                                   # both cars ignored: no car GT left, class left out
    assert "AP_car@0.5" not in out and out["AP_person@0.5"] == 0.0
    with pytest.raises(KeyError, match="num_lidar_points"):
        BoxAP(class_names=["car"], min_gt_points=5).process(pred, dict(gt_boxes=[GT], gt_labels=[LAB], meta=[{}]))
