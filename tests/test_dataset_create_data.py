"""tools/create_data.py: index files load back to the same samples as reading the raw layouts."""
import importlib.util
import json
import os
from pathlib import Path

import numpy as np

from lidar3d.datasets.drow_dataset import DROWDataset
from lidar3d.datasets.jrdb_dataset import JRDBDataset
from lidar3d.datasets.kitti_dataset import KittiDataset
from lidar3d.datasets.nuscenes_dataset import NuScenesDataset
from lidar3d.datasets.scannet_dataset import ScanNetDataset, ScanNetRawDataset

from _jrdb_layout import SEQ, build as build_jrdb
from _nuscenes_layout import build as build_nusc
from _scannet_layout import build_scene
from _drow_layout import write_recording

TOOL = Path(__file__).resolve().parents[1] / "tools" / "create_data.py"


def _tool():
    spec = importlib.util.spec_from_file_location("create_data", TOOL)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _same(a, b, keys):
    for k in keys:
        np.testing.assert_allclose(np.asarray(a[k], dtype=np.float64), np.asarray(b[k], dtype=np.float64), atol=1e-5)


def test_kitti_index_and_database(shared_data, tmp_path):
    _tool().main(["kitti", "--root", str(shared_data / "kitti"), "--out", str(tmp_path)])
    idx = json.load(open(tmp_path / "kitti_infos_val.json"))
    assert [f["frame_id"] for f in idx["frames"]] == ["000001"]
    fast = KittiDataset(str(shared_data / "kitti"), split="val", ann_file=str(tmp_path / "kitti_infos_val.json"))
    slow = KittiDataset(str(shared_data / "kitti"), split="val", missing="skip")
    _same(fast[0], slow[0], ("points", "gt_boxes", "gt_labels"))
    assert list(fast[0]["meta"]["annos"]["name"]) == list(slow[0]["meta"]["annos"]["name"])
    db = json.load(open(tmp_path / "kitti_dbinfos_train.json"))
    assert [e["num_points"] for e in db["Pedestrian"]] == [377] and db["Pedestrian"][0]["difficulty"] == 0
    assert (tmp_path / db["Pedestrian"][0]["path"]).stat().st_size == 377 * 16


def test_nuscenes_index(shared_data, tmp_path):
    build_nusc(str(tmp_path), str(shared_data))
    _tool().main(["nuscenes", "--root", str(tmp_path), "--version", "v1.0-mini"])
    path = tmp_path / "nuscenes_infos_mini_val.json"
    fast = NuScenesDataset(str(tmp_path), version="v1.0-mini", ann_file=str(path), load_sweeps=2, remove_close=0)
    slow = NuScenesDataset(str(tmp_path), version="v1.0-mini", split="mini_val", load_sweeps=2, remove_close=0)
    for i in range(2):
        _same(fast[i], slow[i], ("points", "gt_boxes", "gt_labels"))


def test_scannet_preprocessing(tmp_path):
    build_scene(str(tmp_path / "scans"))
    (tmp_path / "meta_data").mkdir()
    (tmp_path / "meta_data/scannetv2_train.txt").write_text("scene0000_00\nscene0005_00\n")
    _tool().main(["scannet", "--root", str(tmp_path), "--out", str(tmp_path / "proc")])
    a = ScanNetDataset(str(tmp_path / "proc"), split="train")[0]
    b = ScanNetRawDataset(str(tmp_path), scenes=["scene0000_00"])[0]
    _same(a, b, ("points", "pts_semantic_mask", "pts_instance_mask", "gt_boxes", "gt_labels"))


def test_jrdb_association_and_drow_cache(shared_data, tmp_path):
    build_jrdb(str(tmp_path / "jrdb"), str(shared_data))
    _tool().main(["jrdb", "--root", str(tmp_path / "jrdb")])
    assoc = json.load(open(tmp_path / f"jrdb/train_dataset/timestamps/{SEQ}/frames_pc_im_laser.json"))
    assert [d["laser_frame"]["url"] for d in assoc["data"]] == [f"lasers/{SEQ}/000001.txt", f"lasers/{SEQ}/000003.txt"]
    ds = JRDBDataset(str(tmp_path / "jrdb"), sequences=[SEQ])
    assert [ds[i]["meta"]["laser_frame"] for i in range(2)] == [1, 3]
    write_recording(tmp_path / "drow" / "train")
    before = DROWDataset(str(tmp_path / "drow"), num_scans=3)[2]
    _tool().main(["drow", "--root", str(tmp_path / "drow")])
    assert len(list((tmp_path / "drow/train").glob("*.npz"))) == 1
    after = DROWDataset(str(tmp_path / "drow"), num_scans=3)[2]
    _same(before, after, ("scans", "gt_centers"))
