"""The bad-input catalogue: each case gives a clear error naming its file, line or key, and loses nothing."""
import errno
import json
import os
import stat

import numpy as np
import pytest
import torch

from lidar3d.datasets.io import DataFormatError
from lidar3d.datasets.io.bin_reader import read_points_bin
from lidar3d.datasets.io.pcd_reader import read_pcd
from lidar3d.datasets.io.ply_reader import read_ply_vertices
from lidar3d.engine import checkpoint as ckpt_mod
from lidar3d.engine.checkpoint import load_checkpoint, load_model_weights, save_checkpoint


def _ascii_pcd(path, rows, points=None):
    head = ["VERSION 0.7", "FIELDS x y z", "SIZE 4 4 4", "TYPE F F F", "COUNT 1 1 1",
            f"WIDTH {points or len(rows)}", "HEIGHT 1", f"POINTS {points or len(rows)}", "DATA ascii"]
    path.write_text("\n".join(head + [" ".join(r) for r in rows]) + "\n")
    return path


def test_ascii_pcd_with_fewer_rows_than_declared_or_a_word(tmp_path):
    with pytest.raises(DataFormatError, match=r"short\.pcd: the header declares 5 points, the file holds 2"):
        read_pcd(_ascii_pcd(tmp_path / "short.pcd", [["1", "2", "3"], ["4", "5", "6"]], points=5))
    with pytest.raises(DataFormatError, match=r"word\.pcd:11: non-numeric value 'abc'"):
        read_pcd(_ascii_pcd(tmp_path / "word.pcd", [["1", "2", "3"], ["4", "abc", "6"]]))


def test_ascii_ply_with_a_word_names_file_and_line(tmp_path):
    p = tmp_path / "bad.ply"
    p.write_text("ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nend_header\n"
                 "1 2\n3 oops\n")
    with pytest.raises(DataFormatError, match=r"bad\.ply:8: non-numeric value 'oops'"):
        read_ply_vertices(p)


def test_nan_reflectance_names_the_file(tmp_path):
    pts = np.ones((4, 4), np.float32)
    pts[2, 3] = np.nan
    p = tmp_path / "000007.bin"
    pts.tofile(p)
    with pytest.raises(DataFormatError, match=r"000007\.bin: 1 point\(s\) with NaN/inf values \(first at point 2, column 3\)"):
        read_points_bin(p, 4)


def test_kitti_class_typo_is_an_error(shared_data):
    from lidar3d.datasets.kitti_dataset import KittiDataset

    with pytest.raises(ValueError, match=r"unknown class\(es\) \['Pedestrain'\].*Pedestrian"):
        KittiDataset(str(shared_data / "kitti"), split="train", classes=("Car", "Pedestrain", "Cyclist"))


@pytest.mark.parametrize("labels,message", [
    ([{"box": {}}], r"'labels' must map frame file names"),
    ({"abc.pcd": []}, r"'labels' key 'abc\.pcd' is not a frame file name"),
])
def test_jrdb_labels_of_the_wrong_shape_name_the_file(tmp_path, shared_data, labels, message):
    import _jrdb_layout
    from lidar3d.datasets.jrdb_dataset import JRDBDataset

    _jrdb_layout.build(str(tmp_path), str(shared_data))
    path = tmp_path / "train_dataset/labels/labels_3d" / f"{_jrdb_layout.SEQ}.json"
    path.write_text(json.dumps(dict(labels=labels)))
    with pytest.raises(DataFormatError, match=rf"{path.name}: " + message):
        JRDBDataset(str(tmp_path), split="all")


def test_detector_refuses_a_2d_array():
    from lidar3d.apis import Detector
    from lidar3d.models.lidar2d import DROW

    det = Detector(DROW(channels=((8,), (8,), (8,), (8, 8)), cutout=dict(num_points=8)).eval(),
                   scan_angles=np.linspace(-1.9, 1.9, 450))
    with pytest.raises(ValueError, match=r"1-D array of ranges \[P\], got shape \(2, 225\)"):
        det(np.ones((2, 225)))


def test_empty_checkpoint_says_so(tmp_path):
    p = tmp_path / "latest.pth"
    p.write_bytes(b"")
    with pytest.raises(RuntimeError, match=r"latest\.pth: the file is empty \(0 bytes\)"):
        load_checkpoint(str(p))
    p.write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(RuntimeError, match=r"cannot load checkpoint .*latest\.pth: \S"):
        load_checkpoint(str(p))


def test_checkpoint_of_another_model_names_file_and_model(tmp_path):
    a, b = torch.nn.Linear(4, 3), torch.nn.Sequential(torch.nn.Linear(4, 8), torch.nn.Linear(8, 1))
    p = tmp_path / "other.pth"
    save_checkpoint(dict(state_dict=a.state_dict(), config=dict(model=dict(type="ToyLinear"))), str(p))
    with pytest.raises(RuntimeError) as err:
        load_model_weights(b, str(p))
    msg = str(err.value)
    assert "other.pth holds a ToyLinear" in msg and "does not fit Sequential" in msg
    assert "0.weight" in msg and len(msg.splitlines()) == 1


def test_killed_saves_leave_no_temporaries(tmp_path):
    stale = tmp_path / ".latest.pth.abc123.tmp"
    stale.write_bytes(b"x" * 100)
    save_checkpoint(dict(a=torch.zeros(2)), str(tmp_path / "latest.pth"))
    assert not stale.exists() and (tmp_path / "latest.pth").exists()


def test_full_disk_names_the_path_and_keeps_the_previous_checkpoint(tmp_path, monkeypatch):
    path = tmp_path / "latest.pth"
    save_checkpoint(dict(a=torch.zeros(2)), str(path))

    def full(*args, **kwargs):
        raise RuntimeError("[enforce fail at inline_container.cc:672] . unexpected pos 64 vs 0") from \
            OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(ckpt_mod.torch, "save", full)
    with pytest.raises(OSError, match=r"no space left on device while saving checkpoint .*latest\.pth; "
                                      r"the previous checkpoint there is intact"):
        save_checkpoint(dict(a=torch.ones(2)), str(path))
    monkeypatch.undo()
    assert torch.equal(load_checkpoint(str(path))["a"], torch.zeros(2))
    assert not [f for f in os.listdir(tmp_path) if f.endswith(".tmp")]


def test_checkpoints_follow_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        save_checkpoint(dict(a=torch.zeros(1)), str(tmp_path / "c.pth"))
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(tmp_path / "c.pth").st_mode) == 0o644
