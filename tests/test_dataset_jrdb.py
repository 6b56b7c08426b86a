"""JRDB: real binary_compressed clouds merged in the base frame; labels/laser/2D fixtures per FORMAT.md."""
import json
import os

import numpy as np
import pytest
import torch

from lidar3d.datasets.io import DataFormatError, pcd_points, read_pcd
from lidar3d.datasets.jrdb_calib import dr_spaam_calibration, project_to_stitched, read_lidars_yaml
from lidar3d.datasets.jrdb_dataset import JRDBDataset
from lidar3d.datasets.jrdb_splits import THESIS_TEST, THESIS_TRAIN
from lidar3d.ops.boxes import count_points_in_boxes
from lidar3d.registry import DATASETS, build

from _jrdb_layout import SEQ, build as build_fixture


def test_real_frame_merge_and_calibrations(shared_data):
    ds = build(dict(type="JRDBDataset", data_root=str(shared_data / "jrdb"), split="all"), DATASETS)
    assert len(ds) == 1 and "gt_boxes" not in ds[0] and "scans" not in ds[0]
    s = ds[0]
    assert s["points"].shape == (18417 + 17297, 4)
    upper = pcd_points(read_pcd(shared_data / f"jrdb/train_dataset/pointclouds/upper_velodyne/{SEQ}/000000.pcd"))
    c, sn = np.cos(0.085), np.sin(0.085)
    np.testing.assert_allclose(s["points"][:5, 0], c * upper[:5, 0] - sn * upper[:5, 1], atol=1e-5)
    np.testing.assert_allclose(s["points"][:5, 2], upper[:5, 2] + 0.33529, atol=1e-5)
    yaml_cal = read_lidars_yaml(shared_data / "jrdb/train_dataset/calibration/lidars.yaml")
    dr = dr_spaam_calibration()
    np.testing.assert_allclose(yaml_cal["upper2base"], dr["upper2base"], atol=1e-6)
    assert abs(yaml_cal["lower2base"][2, 3] - dr["lower2base"][2, 3]) < 2e-3       # ~1.6 mm apart (FORMAT.md)
    u, v, vis = project_to_stitched(s["points"][:, :3])
    assert u.min() >= 0 and u.max() <= 3760 and vis.mean() > 0.9     # 16-beam lidars: +-15 deg fits the panorama
    _, v2, vis2 = project_to_stitched(np.array([[1.0, 0.0, 5.0], [1.0, 0.0, -5.0], [4.0, 0.0, 0.0]]))
    assert vis2.tolist() == [False, False, True] and v2[2] == pytest.approx(0.4375 * 480)
    front = (np.abs(np.arctan2(s["points"][:, 1], s["points"][:, 0])) < 0.05) & vis
    assert np.abs(u[front] - 1880).max() < 0.05 * 3760 / (2 * np.pi) + 1     # forward is the image centre


def test_thesis_split():
    assert len(THESIS_TRAIN) == 17 and len(THESIS_TEST) == 10 and not set(THESIS_TRAIN) & set(THESIS_TEST)
    assert SEQ in THESIS_TRAIN


def test_fixture_labels_laser_and_camera(tmp_path, shared_data):
    boxes, n1 = build_fixture(str(tmp_path), str(shared_data))
    with pytest.raises(DataFormatError, match="sequence of split 'thesis_train' not found"):
        JRDBDataset(str(tmp_path))
    ds = JRDBDataset(str(tmp_path), split="thesis_train", missing="skip", num_scans=3)
    assert ds.frames == [(SEQ, 0), (SEQ, 1)]
    s0, s1 = ds[0], ds[1]
    assert len(s0["gt_boxes"]) == 2                                   # the bicycle label is not a person
    counts = count_points_in_boxes(torch.from_numpy(s0["points"][:, :3]), torch.from_numpy(s0["gt_boxes"]))
    assert counts.tolist() == [n1, 0] and n1 > 10
    np.testing.assert_array_equal(s0["meta"]["gt_num_points"], [n1, 0])
    np.testing.assert_array_equal(s1["points"], s0["points"])         # binary PCD == binary_compressed PCD
    assert s0["meta"]["laser_frame"] == 1 and s1["meta"]["laser_frame"] == 3   # nearest laser time
    assert s0["scans"].shape == (3, 1091)
    np.testing.assert_allclose(s0["scans"][:, 0], [10, 10, 11])        # indices 1-2, 1-1, 1 clamped at 0
    assert s0["meta"]["gt_num_laser_points"][0] >= 5 and s0["meta"]["gt_num_laser_points"][1] == 0
    r = np.hypot(*s0["gt_centers"][0])
    assert r == pytest.approx(np.hypot(*boxes[0, :2]), rel=1e-5)
    assert s1["meta"]["image_frame"] == 1 and s1["gt_bboxes_2d"].tolist() == [[100, 50, 140, 170]]
    assert s1["meta"]["detections_2d"]["scores"].tolist() == pytest.approx([0.9, 0.3])
    laser_only = JRDBDataset(str(tmp_path), sequences=[SEQ], load_points=False)[0]
    assert "points" not in laser_only and laser_only["scans"].shape == (1, 1091)
    np.testing.assert_array_equal(laser_only["meta"]["gt_num_laser_points"], s0["meta"]["gt_num_laser_points"])


def test_bad_inputs(tmp_path, shared_data):
    build_fixture(str(tmp_path), str(shared_data))
    base = tmp_path / "train_dataset"
    laser = base / "lasers" / SEQ / "000001.txt"
    good = laser.read_text()
    laser.write_text(" ".join(good.split()[:-1]) + "\n")
    ds = JRDBDataset(str(tmp_path), sequences=[SEQ])
    with pytest.raises(DataFormatError, match=r"000001\.txt:1: 1090 ranges, expected 1091"):
        ds[0]
    laser.write_text(good.replace(good.split()[5], "nan", 1))
    with pytest.raises(DataFormatError, match=r"000001\.txt:1: NaN range"):
        ds[0]
    label = base / "labels/labels_3d" / f"{SEQ}.json"
    doc = json.loads(label.read_text())
    del doc["labels"]["000001.pcd"][0]["box"]["rot_z"]
    label.write_text(json.dumps(doc))
    with pytest.raises(DataFormatError, match=r"labels_3d/.*\.json: frame 000001\.pcd object 0 .*rot_z"):
        JRDBDataset(str(tmp_path), sequences=[SEQ], load_laser=False)[1]
    label.write_text('{"labels":\n {"000000.pcd": [}\n}')
    with pytest.raises(DataFormatError, match=r"\.json:2: invalid JSON"):
        JRDBDataset(str(tmp_path), sequences=[SEQ])
