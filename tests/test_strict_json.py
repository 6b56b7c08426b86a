"""Metric and log files are strict JSON: a non-finite value is written as null and logged with its key."""
import json
import math
import types

import numpy as np
import pytest

from lidar3d.engine.hooks.logger_hook import LoggerHook
from lidar3d.evaluation.kitti_ap import kitti_eval
from lidar3d.utils import strict_json


def _strict_load(text):
    def refuse(name):
        raise ValueError(f"non-standard JSON constant {name}")
    return json.loads(text, parse_constant=refuse)


def test_non_finite_values_become_null_and_are_reported():
    obj = {"a": float("nan"), "b": [1.0, np.float32("inf")], "c": {"d": np.array([0.5, -np.inf])}, "e": np.int64(3)}
    text = strict_json.dumps(obj)
    assert _strict_load(text) == {"a": None, "b": [1.0, None], "c": {"d": [0.5, None]}, "e": 3}
    assert strict_json.non_finite_keys(obj) == ["a", "b[1]", "c.d[1]"]
    with pytest.raises(ValueError):
        _strict_load(json.dumps({"x": float("nan")}))    # what plain json.dumps would have written


def test_kitti_class_without_ground_truth_is_null_in_the_log(tmp_path):
    gt = dict(name=np.array(["Car"]), truncated=np.zeros(1), occluded=np.zeros(1, dtype=np.int64),
              bbox=np.array([[0.0, 0.0, 50.0, 100.0]]), boxes_lidar=np.array([[5.0, 0, -1, 3.9, 1.6, 1.5, 0]]))
    dt = dict(name=np.array(["Car"]), bbox=gt["bbox"], boxes_lidar=gt["boxes_lidar"], score=np.array([0.9]))
    metrics = {f"kitti/{k}": v for k, v in kitti_eval([gt], [dt], classes=("Car", "Cyclist")).items()}
    assert math.isnan(metrics["kitti/Cyclist_bev_moderate_R40"])
    logged = []
    runner = types.SimpleNamespace(work_dir=str(tmp_path), by_epoch=True, epoch_number=1, iter=10,
                                   log=logged.append)
    hook = LoggerHook(progress_bar=False)
    hook.before_run(runner)
    hook.after_val(runner, metrics)
    record = _strict_load((tmp_path / "log.jsonl").read_text().splitlines()[-1])
    assert record["kitti/Cyclist_bev_moderate_R40"] is None
    assert record["kitti/Car_bev_easy_R11"] == pytest.approx(100.0 / 11)
    assert any("kitti/Cyclist_bev_moderate_R40" in m and "null" in m for m in logged)
