"""KITTI AP: perfect/no predictions, hand-computed cases (FP, duplicates, ties, DontCare, Van), writer."""
import numpy as np
import pytest

from lidar3d.datasets.kitti_dataset import KittiDataset
from lidar3d.datasets.kitti_label import read_kitti_label
from lidar3d.datasets.collate import collate
from lidar3d.evaluation.kitti_ap import kitti_eval
from lidar3d.registry import METRICS, build


def _frame(n, cls="Pedestrian", x0=5.0):
    boxes = np.zeros((n, 7))
    boxes[:, 0] = x0 + 3.0 * np.arange(n)
    boxes[:, 3:6] = [0.8, 0.6, 1.7]
    return dict(name=np.array([cls] * n), truncated=np.zeros(n), occluded=np.zeros(n, dtype=np.int64),
                bbox=np.tile([0.0, 0.0, 50.0, 100.0], (n, 1)), boxes_lidar=boxes)


def _dets(gt, scores, extra_boxes=None, extra_scores=(), extra_bbox=None):
    boxes = gt["boxes_lidar"]
    bbox = gt["bbox"]
    names = list(gt["name"])
    if extra_boxes is not None:
        boxes = np.concatenate([boxes, extra_boxes])
        bbox = np.concatenate([bbox, extra_bbox if extra_bbox is not None else np.tile([0, 0, 50, 100.0],
                                                                                        (len(extra_boxes), 1))])
        names += ["Pedestrian"] * len(extra_boxes)
    return dict(name=np.array(names), bbox=bbox, boxes_lidar=boxes, score=np.concatenate([scores, extra_scores]))


def test_perfect_and_empty():
    gts = [_frame(8) for _ in range(10)]
    dts = [_dets(g, np.linspace(0.9, 0.1, 8) + 0.01 * k) for k, g in enumerate(gts)]
    ap = kitti_eval(gts, dts, classes=("Pedestrian",))
    assert all(v == pytest.approx(100.0) for v in ap.values())
    empty = [dict(name=np.zeros(0, "<U16"), bbox=np.zeros((0, 4)), boxes_lidar=np.zeros((0, 7)), score=np.zeros(0))
             for _ in gts]
    ap = kitti_eval(gts, empty, classes=("Pedestrian",))
    assert all(v == 0.0 for v in ap.values())


def test_hand_computed_false_positive_on_top():
    # 40 GT, all found (scores 1..40/41) plus one FP with the top score. The devkit samples precision
    # at the 40 TP thresholds: p_k = (k + 1) / (k + 2) for k = 0..39, and p_40 = 0 (recall positions
    # beyond the 40 thresholds). R40 = mean(p_1..p_40), R11 = mean(p_0, p_4, ..., p_40).
    gt = _frame(40)
    far = gt["boxes_lidar"][:1].copy()
    far[0, 1] = 50.0
    dt = _dets(gt, np.arange(40, 0, -1) / 41.0, far, [1.0])
    ap = kitti_eval([gt], [dt], classes=("Pedestrian",), metrics=("bev",))
    p = np.array([(k + 1) / (k + 2) for k in range(40)] + [0.0])
    p = np.maximum.accumulate(p[::-1])[::-1]
    assert ap["Pedestrian_bev_easy_R40"] == pytest.approx(p[1:].sum() / 40 * 100)
    assert ap["Pedestrian_bev_easy_R11"] == pytest.approx(p[::4].sum() / 11 * 100)


def test_duplicates_and_ties_are_false_positives():
    gt = _frame(80)
    scores = np.full(80, 0.5)                      # all tied
    dup = gt["boxes_lidar"].copy()
    ap_clean = kitti_eval([gt], [_dets(gt, scores)], classes=("Pedestrian",), metrics=("3d",))
    ap_dup = kitti_eval([gt], [_dets(gt, scores, dup, np.full(80, 0.5))], classes=("Pedestrian",), metrics=("3d",))
    assert ap_clean["Pedestrian_3d_easy_R40"] == pytest.approx(100.0)
    # every duplicate is tied with its original; at the single threshold precision is 80/160
    assert ap_dup["Pedestrian_3d_easy_R40"] == pytest.approx(50.0)


def test_dontcare_and_neighbour_class_are_ignored():
    gt = _frame(80)
    dc = dict(name=np.array(["DontCare", "Van"]), truncated=np.array([-1.0, 0.0]), occluded=np.array([-1, 0]),
              bbox=np.array([[600.0, 0, 700, 100], [800.0, 0, 900, 100]]), boxes_lidar=np.zeros((2, 7)))
    gt = {k: np.concatenate([gt[k], dc[k]]) for k in gt}
    gt["boxes_lidar"][-1] = [100.0, 0, 0, 4, 2, 1.5, 0]      # a Van
    fp_boxes = np.array([[200.0, 0, 0, 0.8, 0.6, 1.7, 0], [100.0, 0, 0, 4, 2, 1.5, 0]])
    fp_bbox = np.array([[610.0, 10, 690, 90], [800.0, 0, 900, 100]])
    ped = {k: v[:80] for k, v in gt.items()}
    dt = _dets(ped, np.linspace(0.9, 0.2, 80), fp_boxes, [0.95, 0.95], fp_bbox)
    dt["name"][-1] = "Car"
    ap = kitti_eval([gt], [dt], classes=("Pedestrian", "Car"), metrics=("2d", "bev"))
    assert ap["Pedestrian_2d_easy_R40"] == pytest.approx(100.0)    # image metric: inside DontCare, no FP
    assert ap["Pedestrian_bev_easy_R40"] < 100.0                   # BEV: the devkit's DontCare overlap is 0
    assert np.isnan(ap["Car_bev_easy_R40"])                        # only a Van: no counting Car GT
    dt["bbox"][-2] = [100, 0, 180, 100]                            # moved out of the DontCare region
    ap = kitti_eval([gt], [dt], classes=("Pedestrian",), metrics=("2d",))
    assert ap["Pedestrian_2d_easy_R40"] < 100.0


def test_difficulty_filters():
    gt = _frame(80)
    gt["occluded"][:40] = 2                        # largely occluded: hard only
    dt = _dets(gt, np.linspace(0.9, 0.1, 80))
    dt = {k: v[40:] for k, v in dt.items()}        # only the visible half is detected
    ap = kitti_eval([gt], [dt], classes=("Pedestrian",), metrics=("bev",))
    visible = {k: v[40:] for k, v in gt.items()}
    alone = kitti_eval([visible], [dt], classes=("Pedestrian",), metrics=("bev",))
    # easy ignores the occluded half entirely (no FN): same AP as evaluating the visible half alone
    assert ap["Pedestrian_bev_easy_R40"] == alone["Pedestrian_bev_easy_R40"] == pytest.approx(97.5)
    assert ap["Pedestrian_bev_hard_R40"] < 60.0


def test_metric_and_writer_on_real_frames(shared_data, tmp_path):
    ds = KittiDataset(str(shared_data / "kitti"), split="trainval", missing="skip")
    samples = [ds[i] for i in range(len(ds))]
    batch = collate(samples)
    preds = [dict(boxes_3d=s["gt_boxes"], scores_3d=np.linspace(0.9, 0.5, len(s["gt_boxes"])),
                  labels_3d=s["gt_labels"]) for s in samples]
    metric = build(dict(type="KittiMetric", result_dir=str(tmp_path / "results")), METRICS)
    metric.process(preds, batch)
    out = metric.evaluate()
    assert metric.primary in out
    # one pedestrian (000000) counts; with 1 GT the devkit samples only recall position 0
    assert out["kitti/Pedestrian_3d_easy_R11"] == pytest.approx(100.0 / 11)
    back = read_kitti_label(tmp_path / "results/000001.txt")
    gt = read_kitti_label(shared_data / "kitti/training/label_2/000001.txt")
    keep = np.isin(gt["name"], ["Car", "Cyclist"])
    np.testing.assert_allclose(back["location"], gt["location"][keep], atol=0.006)
    np.testing.assert_allclose(back["rotation_y"], gt["rotation_y"][keep], atol=0.006)
    np.testing.assert_allclose(back["alpha"], gt["alpha"][keep], atol=0.02)
    np.testing.assert_allclose(back["bbox"], gt["bbox"][keep], atol=25)       # projected 3D box vs hand-drawn 2D box
    assert np.all(np.isfinite(back["score"]))
