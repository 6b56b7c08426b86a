"""The synthetic dataset configs build their datasets, and tools/visualize.py draws every kind of sample."""
import importlib.util
import os

import pytest

from lidar3d.config import Config
from lidar3d.registry import DATASETS, build

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIGS = ["sim2d_drow", "sim2d_jrdb", "sim3d_jrdb", "sim3d_nuscenes", "simrooms"]


def _visualize_module():
    spec = importlib.util.spec_from_file_location("visualize", os.path.join(REPO, "tools", "visualize.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("name", CONFIGS)
def test_dataset_config_builds_every_split(name):
    cfg = Config.fromfile(os.path.join(REPO, "configs", "_base_", "datasets", f"{name}.py"))
    splits = set()
    for key in ("train_dataloader", "val_dataloader", "test_dataloader"):
        ds_cfg = cfg[key]["dataset"].to_dict()
        if "num_points" in ds_cfg:
            ds_cfg["num_points"] = 2000  # keep the test light
        ds = build(ds_cfg, DATASETS)
        assert len(ds) == ds_cfg["num_samples"]
        splits.add(ds.split)
    assert splits == {"train", "val", "test"}
    sample = ds[0]
    assert ("scans" in sample) or ("points" in sample)


def test_visualize_writes_pngs(tmp_path):
    vis = _visualize_module()
    out = tmp_path / "vis"
    vis.main([os.path.join(REPO, "configs/_base_/datasets/sim3d_jrdb.py"), "--indices", "0", "--out", str(out),
              "--cfg-options", "val_dataloader.dataset.seq_len=2", "val_dataloader.dataset.num_samples=2"])
    vis.main([os.path.join(REPO, "configs/_base_/datasets/simrooms.py"), "--out", str(out),
              "--cfg-options", "val_dataloader.dataset.num_points=2000"])
    names = sorted(p.name for p in out.iterdir())
    assert names == ["sim3d_jrdb_0_bev.png", "sim3d_jrdb_0_camera.png", "sim3d_jrdb_0_laser.png",
                     "sim3d_jrdb_0_semantic.png", "simrooms_0_bev.png", "simrooms_0_semantic.png"]
    assert all((out / n).stat().st_size > 10000 for n in names)
    with pytest.raises(SystemExit, match="out of range"):
        vis.main([os.path.join(REPO, "configs/_base_/datasets/sim2d_drow.py"), "--indices", "9999", "--out", str(out)])
