"""ScanNet detection mAP@0.25/0.5 (hand-computed cases) and mIoU on the raw-format fixture."""
import numpy as np
import pytest

from lidar3d.datasets.collate import collate
from lidar3d.datasets.scannet_classes import DET_CLASSES, SEG_CLASSES
from lidar3d.datasets.scannet_dataset import ScanNetRawDataset
from lidar3d.registry import METRICS, build

from _scannet_layout import build_scene


def _metric():
    return build(dict(type="ScanNetDetMetric"), METRICS)


def _box(x, size=1.0):
    return [x, 0.0, 0.5, size, size, size, 0.0]


def test_perfect_none_and_hand_computed():
    chair = DET_CLASSES.index("chair")
    gt = dict(gt_boxes=[np.array([_box(0.0), _box(5.0)], np.float32)], gt_labels=[np.array([chair, chair])])
    m = _metric()
    m.process([dict(boxes_3d=gt["gt_boxes"][0], scores_3d=np.array([0.9, 0.8]), labels_3d=gt["gt_labels"][0])], gt)
    out = m.evaluate()
    assert out["mAP_axis_aligned@0.25"] == pytest.approx(1.0) and out["mAP_axis_aligned@0.5"] == pytest.approx(1.0)
    m.process([dict(boxes_3d=np.zeros((0, 7)), scores_3d=np.zeros(0), labels_3d=np.zeros(0, int))], gt)
    assert m.evaluate()["mAP_axis_aligned@0.25"] == 0.0
    # TP (0.9), a duplicate of it (0.8: FP), the second GT shifted to IoU 1/3 (0.7), a tie at 0.7 far away
    # IoU 0.25: TP FP TP FP -> P = 1, 1/2, 2/3, 1/2 at R = 1/2, 1/2, 1, 1 -> AP = 0.5 * 1 + 0.5 * 2/3
    # IoU 0.5 : TP FP FP FP -> AP = 0.5
    dets = np.array([_box(0.0), _box(0.05), _box(5.5), _box(20.0)], np.float32)
    m.process([dict(boxes_3d=dets, scores_3d=np.array([0.9, 0.8, 0.7, 0.7]), labels_3d=np.full(4, chair))], gt)
    out = m.evaluate()
    assert out["AP_chair@0.25"] == pytest.approx(0.5 + 0.5 * 2 / 3)
    assert out["AP_chair@0.5"] == pytest.approx(0.5)
    assert m.primary == "mAP_axis_aligned@0.25"


def test_on_fixture_scene_det_and_seg(tmp_path):
    build_scene(str(tmp_path / "scans"))
    ds = ScanNetRawDataset(str(tmp_path), scenes=["scene0000_00"])
    s = ds[0]
    batch = collate([s])
    det = _metric()
    det.process([dict(boxes_3d=s["gt_boxes"], scores_3d=np.ones(len(s["gt_boxes"])), labels_3d=s["gt_labels"])], batch)
    out = det.evaluate()
    assert out["AP_chair@0.5"] == 1.0 and out["AP_table@0.5"] == 1.0 and "AP_bed@0.5" not in out
    seg = build(dict(type="SegMetric", classes=SEG_CLASSES), METRICS)
    pred = s["pts_semantic_mask"].copy()
    pred[pred == SEG_CLASSES.index("chair")] = SEG_CLASSES.index("table")     # chair confused for table
    seg.process([dict(pts_semantic_mask=pred)], batch)
    res = seg.evaluate()
    assert res["IoU/chair"] == 0.0 and res["IoU/table"] == pytest.approx(0.5) and res["IoU/floor"] == 1.0
    assert res["mIoU"] == pytest.approx((1 + 1 + 0 + 0.5) / 4)
