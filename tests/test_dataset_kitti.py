"""KITTI loader on the two real frames: boxes on points, exact label round trip, split files, bad input."""
import shutil

import numpy as np
import pytest
import torch

from lidar3d.datasets.io import DataFormatError
from lidar3d.datasets.kitti_calib import frustum_mask, read_kitti_calib
from lidar3d.datasets.kitti_dataset import KittiDataset
from lidar3d.datasets.kitti_label import (camera_boxes_to_lidar, format_kitti_line, lidar_boxes_to_camera,
                                          read_kitti_label)
from lidar3d.ops.boxes import count_points_in_boxes
from lidar3d.registry import DATASETS, build

CLASSES = ("Car", "Pedestrian", "Cyclist", "Truck")


def test_boxes_hold_points(shared_data):
    ds = build(dict(type="KittiDataset", data_root=str(shared_data / "kitti"), split="trainval", missing="skip",
                    classes=CLASSES), DATASETS)
    assert ds.frame_ids == ["000000", "000001"]
    s0, s1 = ds[0], ds[1]
    assert s0["points"].shape == (115384, 4) and s0["points"].dtype == np.float32
    counts0 = count_points_in_boxes(torch.from_numpy(s0["points"]), torch.from_numpy(s0["gt_boxes"]))
    counts1 = count_points_in_boxes(torch.from_numpy(s1["points"]), torch.from_numpy(s1["gt_boxes"]))
    # provenance: 376 (pedestrian) and 70 / 9 / 18 (truck, car, cyclist); +-2 for boundary points
    assert abs(int(counts0[0]) - 376) <= 2
    np.testing.assert_allclose(counts1.numpy(), [70, 9, 18], atol=2)
    assert [CLASSES[i] for i in s1["gt_labels"]] == ["Truck", "Car", "Cyclist"]
    assert (s1["meta"]["annos"]["name"] == "DontCare").sum() == 4     # kept for the metric, not as boxes


def test_label_round_trip_is_exact(shared_data):
    root = shared_data / "kitti/training"
    for fid in ("000000", "000001"):
        calib = read_kitti_calib(root / f"calib/{fid}.txt")
        annos = read_kitti_label(root / f"label_2/{fid}.txt")
        keep = annos["name"] != "DontCare"
        boxes = camera_boxes_to_lidar(annos["dimensions"][keep], annos["location"][keep], annos["rotation_y"][keep], calib)
        dims, loc, ry = lidar_boxes_to_camera(boxes, calib)
        np.testing.assert_allclose(dims, annos["dimensions"][keep], atol=1e-9)
        np.testing.assert_allclose(loc, annos["location"][keep], atol=1e-9)
        np.testing.assert_allclose(ry, annos["rotation_y"][keep], atol=1e-9)
        lines = open(root / f"label_2/{fid}.txt").read().splitlines()
        idx = np.flatnonzero(keep)
        for k, i in enumerate(idx):
            text = format_kitti_line(annos["name"][i], annos["truncated"][i], annos["occluded"][i], annos["alpha"][i],
                                     annos["bbox"][i], dims[k], loc[k], ry[k])
            assert text == lines[i].strip()


def test_frustum_reduction(shared_data):
    ds = KittiDataset(str(shared_data / "kitti"), split="train", missing="skip", reduce_to_frustum=True)
    s = ds[0]
    assert s["points"].shape[0] == 20285          # provenance: 20 285 points project into image_2
    assert len(s["gt_boxes"]) == 1


def test_split_missing_frames_error(shared_data):
    with pytest.raises(DataFormatError, match=r"000003\.bin: listed in split 'train' but missing"):
        KittiDataset(str(shared_data / "kitti"), split="train")


def _copy_frame(shared_data, tmp_path):
    root = tmp_path / "kitti"
    for sub, ext in (("velodyne", "bin"), ("label_2", "txt"), ("calib", "txt"), ("image_2", "png")):
        (root / "training" / sub).mkdir(parents=True)
        shutil.copy(shared_data / f"kitti/training/{sub}/000001.{ext}", root / f"training/{sub}/000001.{ext}")
    return root


def test_bad_inputs_name_file_and_line(shared_data, tmp_path):
    root = _copy_frame(shared_data, tmp_path)
    label = root / "training/label_2/000001.txt"
    lines = label.read_text().splitlines()
    label.write_text("\n".join(lines[:2] + ["Car 0.00 0 1.85 387.63"] + lines[3:]) + "\n")
    ds = KittiDataset(str(root), frame_ids=["000001"])
    with pytest.raises(DataFormatError, match=r"label_2/000001\.txt:3: expected 15 fields"):
        ds[0]
    label.write_text("\n".join(["Spaceship" + lines[0][5:]] + lines[1:]) + "\n")
    with pytest.raises(DataFormatError, match=r"000001\.txt:1: unknown object type 'Spaceship'"):
        ds[0]
    label.write_text("\n".join(lines) + "\n")
    velo = root / "training/velodyne/000001.bin"
    raw = velo.read_bytes()
    velo.write_bytes(raw[:-4])
    with pytest.raises(DataFormatError, match=r"velodyne/000001\.bin: size .* not a multiple of 16"):
        ds[0]
    pts = np.frombuffer(raw, dtype=np.float32).copy().reshape(-1, 4)
    pts[7, 0] = np.nan
    velo.write_bytes(pts.tobytes())
    with pytest.raises(DataFormatError, match=r"000001\.bin: 1 point\(s\) with NaN"):
        ds[0]
    # a skip is possible, but only when asked for, and it is logged
    velo.write_bytes(b"")
    good = KittiDataset(str(root), frame_ids=["000001"], skip_bad=True)
    with pytest.raises(RuntimeError, match="every frame is bad"):
        good[0]
    calib = root / "training/calib/000001.txt"
    calib.write_text(calib.read_text().replace("R0_rect:", "R0_rect: 1.0"))
    with pytest.raises(DataFormatError, match=r"calib/000001\.txt:5: R0_rect has 10 values"):
        read_kitti_calib(calib)


def test_skip_bad_frame_is_logged(shared_data, tmp_path, caplog):
    root = _copy_frame(shared_data, tmp_path)
    for sub, ext in (("velodyne", "bin"), ("label_2", "txt"), ("calib", "txt")):
        src = root / f"training/{sub}/000001.{ext}"
        (root / f"training/{sub}/000002.{ext}").write_bytes(src.read_bytes())
    (root / "training/velodyne/000001.bin").write_bytes(b"\0" * 17)          # truncated
    ds = KittiDataset(str(root), frame_ids=["000001", "000002"], skip_bad=True)
    with caplog.at_level("WARNING", logger="lidar3d.datasets"):
        s = ds[0]
    assert s["meta"]["frame_id"] == "000002"
    assert "skipping bad frame 0" in caplog.text and "000001.bin" in caplog.text
    with pytest.raises(DataFormatError):
        KittiDataset(str(root), frame_ids=["000001", "000002"])[0]
