"""nuScenes loader on a nuScenes-layout fixture (real keyframe cloud + written tables)."""
import json

import numpy as np
import pytest
import torch

from lidar3d.datasets.io import DataFormatError, read_points_bin
from lidar3d.datasets.nuscenes_dataset import NuScenesDataset
from lidar3d.datasets.nuscenes_geometry import (global_boxes_to_lidar, lidar_boxes_to_global, matrix_to_quaternion,
                                                quaternion_to_matrix)
from lidar3d.ops.boxes import count_points_in_boxes
from lidar3d.registry import DATASETS, build

from _nuscenes_layout import REAL_LIDAR, build as build_fixture


def test_real_pcd_bin(shared_data):
    pts = read_points_bin(shared_data / "nuscenes" / REAL_LIDAR, num_features=5)
    assert pts.shape == (34688, 5)
    assert pts[:, 4].min() == 0 and pts[:, 4].max() == 31 and pts[:, 3].max() <= 255


@pytest.fixture
def nusc_root(tmp_path, shared_data):
    info = build_fixture(str(tmp_path), str(shared_data))
    return tmp_path, info


def test_sweeps_apply_ego_poses(nusc_root):
    root, info = nusc_root
    ds = build(dict(type="NuScenesDataset", data_root=str(root), version="v1.0-mini", split="mini_val",
                    load_sweeps=2, remove_close=0.0), DATASETS)
    assert len(ds) == 2
    s = ds[1]
    pts = s["points"]
    assert pts.shape[1] == 5                                   # x, y, z, intensity, time lag
    lags = np.unique(pts[:, 4])
    np.testing.assert_allclose(lags, [0.0, 1 / 6, 2 / 6], atol=1e-6)
    inv = np.linalg.inv(info["lidar2global"][3])
    expected = info["landmark"] @ inv[:3, :3].T + inv[:3, 3]   # the static landmark in the keyframe's frame
    for lag in lags:
        np.testing.assert_allclose(pts[pts[:, 4] == lag, :3], expected, atol=2e-3)
    # without the pose chain the sweep copies would be metres apart (the ego moves ~1.3 m and turns)
    raw = read_points_bin(s["meta"]["sweeps"][1]["data_path"], num_features=5)
    assert np.abs(raw[:, :3] - expected).max() > 0.5
    assert len(s["meta"]["sweeps"]) == 2 and s["meta"]["sweeps"][0]["time_lag"] < s["meta"]["sweeps"][1]["time_lag"]


def test_boxes_hold_points_and_velocity(nusc_root):
    root, info = nusc_root
    ds = NuScenesDataset(str(root), version="v1.0-mini", split="mini_val", load_sweeps=0)
    for i in range(2):
        s = ds[i]
        assert s["gt_boxes"].shape == (1, 9) and ds.CLASSES[s["gt_labels"][0]] == "car"   # ped (0 pts), debris dropped
        n = count_points_in_boxes(torch.from_numpy(s["points"][:, :3]), torch.from_numpy(s["gt_boxes"][:, :7]))
        assert int(n[0]) > 0
    assert int(n[0]) == 300
    # global yaw 0.3; keyframe 2: ego yaw 0.1 + 0.4 * 0.5 = 0.3, lidar mounted at -pi/2 -> yaw pi/2 in the lidar
    assert np.cos(s["gt_boxes"][0, 6] - np.pi / 2) == pytest.approx(1.0, abs=1e-6)
    np.testing.assert_allclose(s["gt_boxes"][0, 3:6], [4.0, 2.0, 2.0], atol=1e-6)     # (w, l, h) -> (l, w, h)
    v_global = (info["car2"][:2] - info["car1"][:2]) / 0.5
    r = np.linalg.inv(info["lidar2global"][3])[:3, :3]
    np.testing.assert_allclose(s["gt_boxes"][0, 7:9], (r @ np.r_[v_global, 0])[:2], rtol=1e-4, atol=1e-4)


def test_geometry_round_trip():
    rng = np.random.default_rng(1)
    q = rng.normal(size=(20, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 0] < 0] *= -1
    np.testing.assert_allclose(matrix_to_quaternion(quaternion_to_matrix(q)), q, atol=1e-12)
    m = np.eye(4)
    m[:3, :3] = quaternion_to_matrix(q[0])
    m[:3, 3] = [100, 200, 3]
    yawq = matrix_to_quaternion(quaternion_to_matrix(q[0]).T[None] @ quaternion_to_matrix(
        np.c_[np.cos(rng.uniform(-1.5, 1.5, 5) / 2), np.zeros((5, 2)), np.sin(rng.uniform(-1.5, 1.5, 5) / 2)]))
    t, size, vel = rng.normal(size=(5, 3)) * 10, rng.uniform(1, 4, (5, 3)), rng.normal(size=(5, 2))
    boxes = global_boxes_to_lidar(t, size, matrix_to_quaternion(quaternion_to_matrix(q[0])[None] @ quaternion_to_matrix(yawq)),
                                  vel, np.linalg.inv(m))
    t2, s2, q2, v2 = lidar_boxes_to_global(boxes, m)
    np.testing.assert_allclose(t2, t, atol=1e-9)
    np.testing.assert_allclose(s2, size, atol=1e-12)


def test_bad_tables(tmp_path, shared_data):
    build_fixture(str(tmp_path), str(shared_data))
    path = tmp_path / "v1.0-mini" / "sample.json"
    path.write_text('[{"token": "s1",\n "timestamp": }]')
    with pytest.raises(DataFormatError, match=r"sample\.json:2: invalid JSON"):
        NuScenesDataset(str(tmp_path), version="v1.0-mini", split="mini_val")
    with pytest.raises(DataFormatError, match=r"v1\.0-trainval: nuScenes table folder not found"):
        NuScenesDataset(str(tmp_path), version="v1.0-trainval")
