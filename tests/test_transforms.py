"""Transforms: geometry kept consistent (boxes follow points), seeded determinism, GT sampling, voxels."""
import numpy as np
import pytest
import torch

from lidar3d.datasets.base import Compose
from lidar3d.datasets.kitti_dataset import KittiDataset
from lidar3d.datasets.transforms.gt_database import create_gt_database
from lidar3d.ops.boxes import count_points_in_boxes


def _scene(seed=0, n=2000):
    rng = np.random.default_rng(seed)
    pts = np.concatenate([rng.uniform(-20, 20, (n, 3)), rng.random((n, 1))], axis=1).astype(np.float32)
    boxes = np.array([[5.0, 3.0, 0.0, 4.0, 2.0, 1.5, 0.3, 1.0, -0.5], [-6.0, -2.0, 0.5, 1.0, 1.0, 2.0, -1.0, 0, 0]],
                     dtype=np.float32)
    inner = rng.uniform(-0.4, 0.4, (200, 3)) * boxes[0, 3:6]
    c, s = np.cos(0.3), np.sin(0.3)
    inner[:, :2] = inner[:, :2] @ np.array([[c, -s], [s, c]]).T
    pts[:200, :3] = inner + boxes[0, :3]
    return dict(points=pts, gt_boxes=boxes, gt_labels=np.array([0, 1]),
                pts_semantic_mask=np.arange(n) % 5, meta=dict(index=3))


def _counts(s):
    return count_points_in_boxes(torch.from_numpy(s["points"]), torch.from_numpy(s["gt_boxes"][:, :7])).numpy()


@pytest.mark.parametrize("cfg", [
    dict(type="GlobalRotScaleTrans", rot_range=(-3.1, 3.1), scale_ratio_range=(0.9, 1.1), translation_std=(1, 1, 0.2)),
    dict(type="RandomFlip3D", flip_ratio_bev_horizontal=1.0),
    dict(type="RandomFlip3D", flip_ratio_bev_horizontal=0.0, flip_ratio_bev_vertical=1.0),
])
def test_geometry_follows_points_and_is_seeded(cfg):
    before = _scene()
    counts = _counts(before)
    a = Compose([dict(cfg, seed=7)])(_scene())
    assert _counts(a).tolist() == counts.tolist() and counts[0] >= 200
    b = Compose([dict(cfg, seed=7)])(_scene())
    np.testing.assert_array_equal(a["points"], b["points"])
    np.testing.assert_array_equal(a["gt_boxes"], b["gt_boxes"])
    assert np.linalg.norm(a["gt_boxes"][0, 7:9]) == pytest.approx(np.linalg.norm(before["gt_boxes"][0, 7:9]) *
                                                                  (np.linalg.norm(a["gt_boxes"][0, 3:6]) /
                                                                   np.linalg.norm(before["gt_boxes"][0, 3:6])), rel=1e-5)


def test_seed_changes_between_calls_and_seeds():
    t = Compose([dict(type="GlobalRotScaleTrans", seed=1)])
    first = t(_scene())["gt_boxes"][0, 6]
    second = t(_scene())["gt_boxes"][0, 6]                 # same index, next epoch
    other = Compose([dict(type="GlobalRotScaleTrans", seed=2)])(_scene())["gt_boxes"][0, 6]
    assert first != second and first != other


def test_shuffle_range_filter_masks_follow():
    s = _scene()
    key = s["points"][:, 0] * 1000 + s["points"][:, 1]
    ref = dict(zip(key.tolist(), s["pts_semantic_mask"].tolist()))
    out = Compose([dict(type="PointShuffle", seed=0), dict(type="PointsRangeFilter", point_cloud_range=[-10, -10, -5, 10, 10, 5]),
                   dict(type="ObjectRangeFilter", point_cloud_range=[0, 0, -5, 10, 10, 5])])(s)
    assert (np.abs(out["points"][:, :2]) < 10).all() and len(out["points"]) == len(out["pts_semantic_mask"])
    k2 = out["points"][:, 0] * 1000 + out["points"][:, 1]
    assert [ref[k] for k in k2.tolist()] == out["pts_semantic_mask"].tolist()
    assert out["gt_labels"].tolist() == [0]
    with pytest.raises(ValueError, match="no point"):
        Compose([dict(type="PointsRangeFilter", point_cloud_range=[100, 100, 100, 101, 101, 101])])(_scene())


def test_room_crop_and_scan_subsample():
    s = Compose([dict(type="RandomRoomCrop", crop_size=10.0, min_points=10, seed=0)])(_scene())
    assert np.ptp(s["points"][:, 0]) <= 10.0 + 1e-5 and len(s["pts_semantic_mask"]) == len(s["points"])
    scan = dict(scans=np.arange(20.0).reshape(2, 10), scan_angles=np.linspace(-1, 1, 10))
    out = Compose([dict(type="ScanSubsample", factor=3)])(scan)
    assert out["scans"].tolist() == [[0, 3, 6, 9], [10, 13, 16, 19]] and len(out["scan_angles"]) == 4


def test_object_sample_from_kitti_database(shared_data, tmp_path):
    ds = KittiDataset(str(shared_data / "kitti"), split="trainval", missing="skip",
                      classes=("Car", "Pedestrian", "Cyclist", "Truck"))
    db = create_gt_database(ds, str(tmp_path), "kitti")
    sample = ds[0]                                        # one pedestrian
    n_before = len(sample["gt_boxes"])
    groups = dict(Car=1, Cyclist=1, Truck=1)
    hard_only = Compose([dict(type="ObjectSample", db_info_path=db, classes=ds.CLASSES, seed=0, sample_groups=groups)])
    # the far car (21 px high) and the occluded cyclist fit no KITTI difficulty: only the truck is drawn
    assert ds.CLASSES[hard_only(ds[0])["gt_labels"][-1]] == "Truck" and len(hard_only(ds[0])["gt_boxes"]) == 2
    t = Compose([dict(type="ObjectSample", db_info_path=db, classes=ds.CLASSES, seed=0, max_difficulty=-1,
                      sample_groups=groups, min_points=dict(Car=5))])
    out = t(sample)
    assert len(out["gt_boxes"]) == n_before + 3
    assert sorted(out["gt_labels"].tolist()) == [0, 1, 2, 3]
    counts = _counts(out)
    np.testing.assert_allclose(counts[1:], [9, 18, 71], atol=2)   # the pasted objects bring their points
