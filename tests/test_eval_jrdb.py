"""JRDB AP_box / AP_BEV / AP_centroid, default vs 2D-visible, distance and crowd bins (hand-computed)."""
import numpy as np
import pytest

from lidar3d.registry import METRICS, build


def _person(x, y, z=0.0):
    return [x, y, z, 0.6, 0.6, 1.7, 0.0]


def _batch(gt, n3d, n2d):
    return dict(gt_boxes=[np.array(gt, np.float32)], gt_labels=[np.zeros(len(gt), int)],
                meta=[dict(gt_num_points=np.array(n3d), gt_num_laser_points=np.array(n2d))])


def _run(metric_cfg, preds, gt, n3d, n2d):
    m = build(dict(type="JRDBMetric", **metric_cfg), METRICS)
    m.process([preds], _batch(gt, n3d, n2d))
    return m.evaluate()


GT = [_person(2, 0), _person(5, 1), _person(8, -2)]


def test_perfect_and_none():
    out = _run({}, dict(boxes_3d=np.array(GT), scores_3d=np.array([0.9, 0.8, 0.7])), GT, [50, 50, 50], [9, 9, 9])
    for k in ("box", "bev", "centroid"):
        assert out[f"jrdb/AP_{k}_default"] == pytest.approx(1.0) and out[f"jrdb/AP_{k}_2d_visible"] == pytest.approx(1.0)
    out = _run({}, dict(boxes_3d=np.zeros((0, 7)), scores_3d=np.zeros(0)), GT, [50, 50, 50], [9, 9, 9])
    assert out["jrdb/AP_box_default"] == 0.0 and out["jrdb/AP_centroid_2d_visible"] == 0.0


def test_criteria_differ_and_settings_ignore():
    # det 0 lifted 1 m: BEV and centroid hit; 3D IoU = 0.36*0.7 / (2*0.612 - 0.252) = 0.26 < 0.3: a miss
    dets = np.array([_person(2, 0, 1.0), _person(5.4, 1), _person(8, -2)])
    out = _run({}, dict(boxes_3d=dets, scores_3d=np.array([0.9, 0.8, 0.7])), GT, [50, 50, 50], [9, 9, 9])
    # det 1 shifted 0.4 m: BEV IoU = 0.2 * 0.6 / (0.72 - 0.12) = 0.2 -> miss for box/bev, hit for centroid
    # box: FP, FP, TP -> P = 0, 0, 1/3 at R = 0, 0, 1/3 -> AP = 1/9 ; bev: TP, FP, TP -> AP = 1/3 + 1/3 * 2/3
    assert out["jrdb/AP_box_default"] == pytest.approx(1 / 9)
    assert out["jrdb/AP_bev_default"] == pytest.approx(1 / 3 + 2 / 9)
    assert out["jrdb/AP_centroid_default"] == pytest.approx(1.0)
    # GT 2 has only 3 3D points and 1 laser point: ignored in both settings, its detection is no FP
    dets = np.array(GT[:2] + [GT[2]])
    out = _run({}, dict(boxes_3d=dets, scores_3d=np.array([0.5, 0.6, 0.9])), GT, [50, 50, 3], [9, 1, 9])
    assert out["jrdb/num_gt_default"] == 2 and out["jrdb/num_gt_2d_visible"] == 2
    assert out["jrdb/AP_box_default"] == pytest.approx(1.0)
    # 2D-visible ignores GT 1 instead; its detection (0.6) is ignored, GT 2 is found -> AP 1
    assert out["jrdb/AP_box_2d_visible"] == pytest.approx(1.0)
    # a 2D detector: centres only, centroid AP only
    out = _run({}, dict(centers=np.array(GT)[:, :2], scores=np.array([0.9, 0.8, 0.7])), GT, [50, 50, 50], [9, 9, 9])
    assert out["jrdb/AP_centroid_default"] == pytest.approx(1.0) and "jrdb/AP_box_default" not in out


def test_duplicates_ties_distance_and_crowd_bins():
    gt = [_person(1.0, 0), _person(1.0, 1.0), _person(6.0, 0)]          # two close together, one far
    dets = np.array([_person(1.0, 0), _person(1.1, 0), _person(6.0, 0)])  # a duplicate of GT 0, GT 1 missed
    out = _run(dict(distance_bins=[0, 5], crowd_bins=[0, 1]),
               dict(boxes_3d=dets, scores_3d=np.array([0.8, 0.8, 0.8])), gt, [50] * 3, [9] * 3)
    # tie at 0.8, input order kept: TP, FP, TP -> P 1, 1/2, 2/3 at R 1/3, 1/3, 2/3 -> AP = 1/3 + 1/3 * 2/3
    assert out["jrdb/AP_centroid_default"] == pytest.approx(1 / 3 + 2 / 9)
    # window [0, 2): GTs 0 and 1, detections within [-0.5, 2.5): TP, FP -> AP = 1/2
    assert out["jrdb/num_gt_default_dist_0-2"] == 2
    assert out["jrdb/AP_centroid_default_dist_0-2"] == pytest.approx(0.5)
    assert out["jrdb/AP_centroid_default_dist_5-7"] == pytest.approx(1.0)
    # group sizes: GT 0 and 1 have one neighbour within 1.5 m, GT 2 none
    assert out["jrdb/num_gt_default_group_1"] == 2 and out["jrdb/num_gt_default_group_0"] == 1
    # group 0: GT 2 counted; GT 0 ignored (its det ignored), the duplicate of GT 0 is a false positive
    #   ordered dets: ignored, FP, TP -> P = 0, 1/2 at R = 0, 1 -> AP = 1/2
    assert out["jrdb/AP_centroid_default_group_0"] == pytest.approx(0.5)
