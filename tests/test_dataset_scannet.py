"""ScanNet raw and preprocessed loaders on a raw-format fixture; real split lists; bad input."""
import json
import os

import numpy as np
import pytest
import torch

from lidar3d.datasets.io import DataFormatError
from lidar3d.datasets.scannet_classes import DET_CLASSES, SEG_CLASSES
from lidar3d.datasets.scannet_dataset import ScanNetDataset, ScanNetRawDataset, read_scene_list
from lidar3d.datasets.scannet_scene import read_raw_scene, write_preprocessed_scene

from _scannet_layout import OBJECTS, build_scene


def test_real_split_lists(shared_data):
    meta = shared_data / "scannet/meta_data"
    counts = {s: len(read_scene_list(meta / f"scannetv2_{s}.txt")) for s in ("train", "val", "test")}
    assert counts == dict(train=1201, val=312, test=100)
    assert "scene0000_00" in read_scene_list(meta / "scannetv2_train.txt")


@pytest.fixture
def raw_root(tmp_path):
    aligned, rgb = build_scene(str(tmp_path / "scans"))
    (tmp_path / "meta_data").mkdir()
    (tmp_path / "meta_data/scannetv2_train.txt").write_text("scene0000_00\nscene0001_00\n")
    return tmp_path, aligned, rgb


def test_raw_scene_targets(raw_root):
    root, aligned, rgb = raw_root
    ds = ScanNetRawDataset(str(root), split="train", missing="skip")
    assert ds.scene_ids == ["scene0000_00"]
    s = ds[0]
    np.testing.assert_allclose(s["points"][:, :3], aligned, atol=1e-4)        # axis alignment applied
    np.testing.assert_allclose(s["points"][:, 3:], rgb / 255.0, atol=1e-6)
    sem = s["pts_semantic_mask"]
    assert [SEG_CLASSES[i] for i in sem[::200][:4]] == ["floor", "wall", "chair", "table"] and (sem[800:] == -1).all()
    assert s["pts_instance_mask"][::200].tolist() == [0, 1, 2, 3, 4]
    assert [DET_CLASSES[i] for i in s["gt_labels"]] == ["chair", "table"]       # floor/wall/lamp are not detected
    for box, (_, _, centre, size) in zip(s["gt_boxes"], OBJECTS[2:4]):
        np.testing.assert_allclose(box[:3], centre, atol=1e-4)
        np.testing.assert_allclose(box[3:6], size, atol=1e-4)
    from lidar3d.ops.boxes import points_in_boxes
    inside = points_in_boxes(torch.from_numpy(s["points"][:, :3]), torch.from_numpy(s["gt_boxes"]), margin=1e-3).numpy()
    for j, inst in enumerate((2, 3)):                       # every point of the object is in its box
        own = s["pts_instance_mask"] == inst
        assert inside[own, j].all() and inside[:, j].sum() >= 200


def test_preprocessed_layout_matches_raw(raw_root):
    root, _, _ = raw_root
    raw = read_raw_scene(str(root / "scans/scene0000_00"))
    out = root / "processed"
    entry = write_preprocessed_scene(raw, str(out), "scene0000_00")
    (out / "scannet_infos_train.json").write_text(json.dumps(dict(scenes=[entry])))
    a = ScanNetRawDataset(str(root), scenes=["scene0000_00"])[0]
    b = ScanNetDataset(str(out), split="train", scenes=["scene0000_00"])[0]
    for k in ("points", "pts_semantic_mask", "pts_instance_mask", "gt_boxes", "gt_labels"):
        np.testing.assert_allclose(a[k], b[k], atol=1e-5)


def test_bad_inputs(raw_root):
    root, _, _ = raw_root
    base = root / "scans/scene0000_00/scene0000_00"
    with pytest.raises(DataFormatError, match=r"scene0001_00: scene listed in split 'train' is missing"):
        ScanNetRawDataset(str(root), split="train")
    segs_path = f"{base}_vh_clean_2.0.010000.segs.json"
    good = open(segs_path).read()
    segs = json.loads(good)
    segs["segIndices"] = segs["segIndices"][:-3]
    json.dump(segs, open(segs_path, "w"))
    ds = ScanNetRawDataset(str(root), scenes=["scene0000_00"])
    with pytest.raises(DataFormatError, match=r"segs\.json: segIndices has 997 entries, the mesh has 1000"):
        ds[0]
    open(segs_path, "w").write(good)
    open(f"{base}.aggregation.json", "w").write('{"segGroups": [\n  {"id": 0,,}]}')
    with pytest.raises(DataFormatError, match=r"aggregation\.json:2: invalid JSON"):
        read_raw_scene(str(root / "scans/scene0000_00"))
    open(f"{base}.txt", "w").write("sceneType = x\naxisAlignment = 1 0 0\n")
    from lidar3d.datasets.scannet_scene import read_axis_alignment
    with pytest.raises(DataFormatError, match=r"scene0000_00\.txt:2: axisAlignment has 3 values"):
        read_axis_alignment(f"{base}.txt")
    (root / "meta_data/bad.txt").write_text("scene0000_00\nroom_12\n")
    with pytest.raises(DataFormatError, match=r"bad\.txt:2: 'room_12' is not a scene id"):
        read_scene_list(root / "meta_data/bad.txt")


def test_label_map_tsv(raw_root):
    root, _, _ = raw_root
    tsv = root / "scannetv2-labels.combined.tsv"
    tsv.write_text("id\traw_category\tcategory\tnyu40id\n1\tfloor\tfloor\t2\n2\twall\twall\t1\n3\tchair\tchair\t5\n"
                   "4\ttable\ttable\t7\n5\tlamp\tlamp\t35\n")
    a = ScanNetRawDataset(str(root), scenes=["scene0000_00"], label_map_file=str(tsv))[0]
    assert [DET_CLASSES[i] for i in a["gt_labels"]] == ["chair", "table"]
    tsv.write_text("id\traw_category\tcategory\tnyu40id\n1\tfloor\tfloor\tx\n")
    with pytest.raises(DataFormatError, match=r"\.tsv:2: needs integer 'nyu40id'"):
        ScanNetRawDataset(str(root), scenes=["scene0000_00"], label_map_file=str(tsv))
    tsv.write_text("id\traw_category\tcategory\tnyu40id\n1\tfloor\tfloor\t2\n")
    with pytest.raises(DataFormatError, match=r"aggregation\.json: object 1 has raw label 'wall' not in the label map"):
        ScanNetRawDataset(str(root), scenes=["scene0000_00"], label_map_file=str(tsv))[0]
