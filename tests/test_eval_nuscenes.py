"""nuScenes results JSON and mAP/NDS through the official devkit, on the nuScenes-layout fixture."""
import json

import numpy as np
import pytest

pytest.importorskip("nuscenes")

from lidar3d.datasets.collate import collate
from lidar3d.datasets.nuscenes_dataset import NuScenesDataset
from lidar3d.registry import METRICS, build

from _nuscenes_layout import build as build_fixture


def _run(root, preds_fn, tmp_path):
    ds = NuScenesDataset(str(root), version="v1.0-mini", split="mini_val", load_sweeps=0)
    samples = [ds[i] for i in range(len(ds))]
    metric = build(dict(type="NuScenesMetric", data_root=str(root), version="v1.0-mini", eval_set="mini_val",
                        result_path=str(tmp_path / "results_nusc.json")), METRICS)
    metric.process([preds_fn(s) for s in samples], collate(samples))
    return metric.evaluate()


def test_perfect_and_empty_predictions(tmp_path, shared_data):
    root = tmp_path / "nusc"
    build_fixture(str(root), str(shared_data))
    perfect = _run(root, lambda s: dict(boxes_3d=s["gt_boxes"], scores_3d=np.full(len(s["gt_boxes"]), 0.9),
                                        labels_3d=s["gt_labels"]), tmp_path)
    assert perfect["nuscenes/AP_car"] == pytest.approx(1.0)
    assert perfect["nuscenes/mAP"] == pytest.approx(0.1)        # 1 of the 10 classes has GT
    assert perfect["nuscenes/car_trans_err"] < 1e-3 and perfect["nuscenes/car_vel_err"] < 1e-3
    assert perfect["nuscenes/car_orient_err"] < 1e-3 and perfect["nuscenes/car_scale_err"] < 1e-3
    doc = json.load(open(tmp_path / "results_nusc.json"))
    assert set(doc["meta"]) == {"use_camera", "use_lidar", "use_radar", "use_map", "use_external"}
    box = doc["results"]["s2"][0]
    assert box["detection_name"] == "car" and box["attribute_name"] == "vehicle.moving"
    assert box["size"] == pytest.approx([2.0, 4.0, 2.0], abs=1e-5)
    empty = _run(root, lambda s: dict(boxes_3d=np.zeros((0, 9)), scores_3d=np.zeros(0), labels_3d=np.zeros(0, int)),
                 tmp_path)
    assert empty["nuscenes/mAP"] == 0.0
    # a box 3 m off is outside the 0.5/1/2 m thresholds and inside 4 m: AP = 1/4 of the perfect one
    def shifted(s):
        b = s["gt_boxes"].copy()
        b[:, 0] += 3.0
        return dict(boxes_3d=b, scores_3d=np.full(len(b), 0.9), labels_3d=s["gt_labels"])
    assert _run(root, shifted, tmp_path)["nuscenes/AP_car"] == pytest.approx(0.25)
