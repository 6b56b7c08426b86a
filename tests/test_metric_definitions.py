"""Edge cases that pin each metric to the official definition docs/datasets.md names for it:
ScanNet detection (VoteNet / 3DETR ``eval_det``), ScanNet segmentation (the benchmark's
``evaluate_semantic_label``), BoxAP (PASCAL VOC), JRDB (thesis 6.2.4)."""
import numpy as np
import pytest

from lidar3d.registry import METRICS, build


def _box(x, y=0.5, z=0.5, dx=1.0, dy=1.0, dz=1.0):
    return [x, y, z, dx, dy, dz, 0.0]


def _det_metric(cfg, samples):
    m = build(cfg, METRICS)
    for pred, gt_boxes, gt_labels in samples:
        m.process([dict(boxes_3d=np.array(pred[0], np.float32).reshape(-1, 7), scores_3d=np.array(pred[1], np.float32),
                        labels_3d=np.array(pred[2], np.int64))],
                  dict(gt_boxes=[np.array(gt_boxes, np.float32).reshape(-1, 7)], gt_labels=[np.array(gt_labels, np.int64)]))
    return m.evaluate()


SCANNET = dict(type="ScanNetDetMetric", class_names=["chair", "table", "sofa"])


def test_scannet_iou_must_exceed_the_threshold_voc_boxap_takes_it():
    # a quarter of the GT's volume, nested: axis-aligned IoU exactly 0.25
    gt = [_box(0.5)]
    quarter = [[_box(0.125, dx=0.25)], [0.9], [0]]
    assert _det_metric(SCANNET, [(quarter, gt, [0])])["AP_chair@0.25"] == 0.0
    more = [[_box(0.13, dx=0.26)], [0.9], [0]]
    assert _det_metric(SCANNET, [(more, gt, [0])])["AP_chair@0.25"] == pytest.approx(1.0)
    voc = dict(type="BoxAP", class_names=["chair", "table", "sofa"], iou_type="axis_aligned")
    assert _det_metric(voc, [(quarter, gt, [0])])["AP_chair@0.25"] == pytest.approx(1.0)


def test_scannet_detection_whose_best_gt_is_taken_is_a_false_positive():
    # GT A at x=0.5, GT B at x=1.3 (overlapping). d1 sits on A; d2 overlaps A best (0.6) but also B (0.33):
    # in eval_det d2 looks only at its best GT, A, already taken -> FP, B stays missed.
    gts = [_box(0.5), _box(1.3)]
    d1, d2 = _box(0.5), _box(0.75)
    out = _det_metric(SCANNET, [(([d1, d2], [0.9, 0.8], [0, 0]), gts, [0, 0])])
    # TP then FP with 2 GT: precision 1, 1/2 at recall 1/2, 1/2 -> AP = 1/2
    assert out["AP_chair@0.25"] == pytest.approx(0.5)


def test_scannet_mean_over_classes_with_ground_truth():
    # chair: perfect; table: GT but no detection (counts 0); sofa: detections, no GT (left out)
    sample = (([_box(0.5), _box(5.0)], [0.9, 0.8], [0, 2]), [_box(0.5), _box(3.0)], [0, 1])
    out = _det_metric(SCANNET, [sample])
    assert out["AP_chair@0.25"] == pytest.approx(1.0) and out["AP_table@0.25"] == 0.0
    assert "AP_sofa@0.25" not in out and out["mAP_axis_aligned@0.25"] == pytest.approx(0.5)
    # a scene without GT: its detections are false positives of their class
    empty_scene = (([_box(9.0)], [0.95], [0]), np.zeros((0, 7)), [])
    out = _det_metric(SCANNET, [sample, empty_scene])
    assert out["AP_chair@0.25"] == pytest.approx(0.5)


def test_scannet_segmentation_ignores_unlabelled_points_also_as_false_positives():
    m = build(dict(type="SegMetric", num_classes=3), METRICS)
    gt = np.array([0, 0, 1, 1, -1, -1, -1])
    pred = np.array([0, 0, 1, 0, 2, 2, 2])          # predictions on unlabelled points do not count
    m.process([dict(pts_semantic_mask=pred)], dict(pts_semantic_mask=[gt]))
    out = m.evaluate()
    assert out["IoU/class_0"] == pytest.approx(2 / 3) and out["IoU/class_1"] == pytest.approx(1 / 2)
    assert "IoU/class_2" not in out and out["mIoU"] == pytest.approx((2 / 3 + 1 / 2) / 2)
    # a class predicted on labelled points but absent from the ground truth has IoU 0 and counts
    m.process([dict(pts_semantic_mask=np.array([0, 0, 1, 2]))], dict(pts_semantic_mask=[np.array([0, 0, 1, 1])]))
    out = m.evaluate()
    assert out["IoU/class_2"] == 0.0 and out["mIoU"] == pytest.approx((1 + 0.5 + 0) / 3)


def _person(x, y=0.0, z=0.0, dx=0.6):
    return [x, y, z, dx, 0.6, 1.7, 0.0]


def _jrdb(preds, gt, n3d, **kw):
    m = build(dict(type="JRDBMetric", settings=("default",), **kw), METRICS)
    m.process([dict(boxes_3d=np.array(preds[0]).reshape(-1, 7), scores_3d=np.array(preds[1]))],
              dict(gt_boxes=[np.array(gt, np.float32).reshape(-1, 7)], gt_labels=[np.zeros(len(gt), int)],
                   meta=[dict(gt_num_points=np.array(n3d), gt_num_laser_points=np.full(len(gt), 9))]))
    return m.evaluate()


def test_jrdb_thresholds_are_strict_and_points_inclusive():
    gt = [_person(2.0)] * 1 + [_person(6.0)]
    # a nested box of 0.29 / 0.31 of the length: BEV and 3D IoU 0.29 (miss) / 0.31 (hit) at JRDB's 0.3
    for frac, hit in ((0.29, False), (0.31, True)):
        out = _jrdb(([_person(2.0, dx=0.6 * frac), _person(6.0)], [0.9, 0.8]), gt, [50, 50])
        for kind in ("bev", "box"):
            assert (out[f"jrdb/AP_{kind}_default"] == pytest.approx(1.0)) == hit, (frac, kind)
    # centroid distance exactly 0.5 m (x 6.0 -> 6.5, exactly representable) is a miss
    out = _jrdb(([_person(2.0), _person(6.5)], [0.9, 0.8]), gt, [50, 50])
    assert out["jrdb/AP_centroid_default"] == pytest.approx(0.5)
    # a GT with exactly 10 points counts, 9 does not (its detection is neither TP nor FP)
    out = _jrdb(([_person(2.0), _person(6.0)], [0.9, 0.8]), gt, [10, 9])
    assert out["jrdb/num_gt_default"] == 1.0 and out["jrdb/AP_box_default"] == pytest.approx(1.0)


def test_jrdb_each_gt_matches_one_detection():
    gt = [_person(2.0)]
    out = _jrdb(([_person(2.0), _person(2.05)], [0.9, 0.8]), gt, [50])
    assert out["jrdb/AP_centroid_default"] == pytest.approx(1.0)   # the duplicate comes after recall 1
    out = _jrdb(([_person(2.05), _person(2.0)], [0.9, 0.95]), gt, [50])
    assert out["jrdb/AP_centroid_default"] == pytest.approx(1.0)
    out = _jrdb(([_person(2.0), _person(2.05)], [0.8, 0.9]), [_person(2.0), _person(9.0)], [50, 50])
    assert out["jrdb/AP_centroid_default"] == pytest.approx(0.5)
