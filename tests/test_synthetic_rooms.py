"""SimRooms: contract, determinism, disjoint splits, boxes contain their instances' points."""
import numpy as np
import pytest
import torch

from lidar3d.datasets.collate import collate
from lidar3d.datasets.synthetic import SimRooms
from lidar3d.datasets.synthetic.sim_rooms import DET_CLASSES, ROOM_TYPES, SEG_CLASSES
from lidar3d.ops.boxes import points_in_boxes
from lidar3d.registry import DATASETS, build


@pytest.fixture(scope="module")
def rooms():
    ds = build(dict(type="SimRooms", num_samples=6, num_points=20000), DATASETS)
    return ds, [ds[i] for i in range(len(ds))]


def test_sample_contract(rooms):
    ds, samples = rooms
    for s in samples:
        n = len(s["points"])
        assert s["points"].shape == (n, 6) and s["points"].dtype == np.float32 and 15000 <= n <= 20000
        assert s["pts_semantic_mask"].shape == (n,) and s["pts_semantic_mask"].dtype == np.int64
        assert s["pts_instance_mask"].shape == (n,)
        assert s["pts_semantic_mask"].min() >= -1 and s["pts_semantic_mask"].max() < len(SEG_CLASSES)
        assert 0 <= s["points"][:, 3:].min() and s["points"][:, 3:].max() <= 1
        assert s["gt_boxes"].shape[1] == 7 and (s["gt_boxes"][:, 6] == 0).all()
        assert len(s["gt_labels"]) == len(s["gt_boxes"]) and (s["gt_labels"] < len(DET_CLASSES)).all()
        # floor at z = 0 and walls present
        sem = s["pts_semantic_mask"]
        assert (sem == SEG_CLASSES.index("floor")).sum() > 0.05 * n and (sem == SEG_CLASSES.index("wall")).sum() > 0.1 * n
        assert abs(np.median(s["points"][sem == SEG_CLASSES.index("floor"), 2])) < 0.02
    assert ds.metainfo["det_classes"] == DET_CLASSES == ds.metainfo["classes"]
    assert ds.metainfo["seg_classes"] == SEG_CLASSES

    batch = collate(samples[:2])
    assert batch["points"].shape[1] == 7 and len(batch["gt_boxes"]) == 2


def test_label_spaces_match_the_scannet_loader():
    from lidar3d.datasets import scannet_classes
    assert SEG_CLASSES == scannet_classes.SEG_CLASSES
    assert DET_CLASSES == scannet_classes.DET_CLASSES


def test_boxes_contain_their_instance_points(rooms):
    _, samples = rooms
    for s in samples:
        pts = torch.from_numpy(s["points"][:, :3])
        inside = points_in_boxes(pts, torch.from_numpy(s["gt_boxes"]), margin=0.03).numpy()   # [N, M]
        for m, inst in enumerate(s["meta"]["box_instance_ids"]):
            own = s["pts_instance_mask"] == inst
            assert own.sum() >= 5
            assert inside[own, m].mean() > 0.99                 # noise is 5 mm, margin 3 cm
            # labels agree: the instance's points carry the box's class
            assert (s["pts_semantic_mask"][own] == s["gt_labels"][m] + 2).all()


def test_determinism_and_disjoint_splits():
    a = SimRooms(num_samples=2, num_points=5000, seed=1)[1]
    b = SimRooms(num_samples=2, num_points=5000, seed=1)[1]
    np.testing.assert_array_equal(a["points"], b["points"])
    np.testing.assert_array_equal(a["gt_boxes"], b["gt_boxes"])
    c = SimRooms(split="val", num_samples=2, num_points=5000, seed=1)[1]
    assert a["points"].shape != c["points"].shape or not np.array_equal(a["points"], c["points"])


def test_every_room_type_builds_and_classes_cover_the_benchmark():
    seen = set()
    for i, rt in enumerate(sorted(ROOM_TYPES)):
        ds = SimRooms(num_samples=3, num_points=3000, room_types=[rt], seed=i)
        for j in range(3):
            s = ds[j]
            assert s["meta"]["room_type"] == rt
            seen.update(np.unique(s["pts_semantic_mask"]).tolist())
    assert len(seen - {-1}) >= 16


def test_bad_arguments():
    with pytest.raises(ValueError, match="garage"):
        SimRooms(room_types=["garage"])
    with pytest.raises(ValueError, match="split"):
        SimRooms(split="dev")
    with pytest.raises(IndexError):
        SimRooms(num_samples=2)[2]
