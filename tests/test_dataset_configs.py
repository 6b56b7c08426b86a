"""configs/_base_/datasets for the real datasets: parse, name registered parts, and build on samples."""
import glob
import os
from pathlib import Path

import numpy as np
import pytest

from lidar3d.config import Config
from lidar3d.registry import DATASETS, METRICS, TRANSFORMS, build

REPO = Path(__file__).resolve().parents[1]
PATHS = [f"_base_/datasets/{n}.py" for n in ("kitti_3d_3class", "nuscenes_10sweeps", "scannet_seg", "scannet_det",
                                              "jrdb_3d")] + ["lidar2d/drow_t1_jrdb.py", "lidar2d/drow_t1_drow.py"]


@pytest.mark.parametrize("path", PATHS)
def test_config_parts_are_registered(path):
    cfg = Config.fromfile(str(REPO / "configs" / path))
    for key in ("train_dataloader", "val_dataloader"):
        ds = cfg[key]["dataset"]
        assert ds["type"] in DATASETS
        for t in ds.get("pipeline", []):
            assert t["type"] in TRANSFORMS
    assert cfg["val_evaluator"]["type"] in METRICS


def test_kitti_config_builds_and_runs_pipeline(shared_data, tmp_path):
    import importlib.util

    spec = importlib.util.spec_from_file_location("create_data", REPO / "tools/create_data.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    tool.main(["kitti", "--root", str(shared_data / "kitti"), "--out", str(tmp_path)])
    cfg = Config.fromfile(str(REPO / "configs/_base_/datasets/kitti_3d_3class.py"))
    ds_cfg = cfg["train_dataloader"]["dataset"].to_dict()
    ds_cfg.update(data_root=str(shared_data / "kitti"), ann_file=str(tmp_path / "kitti_infos_train.json"))
    ds_cfg["pipeline"][0]["db_info_path"] = str(tmp_path / "kitti_dbinfos_train.json")
    ds = build(ds_cfg, DATASETS)
    a, b = ds[0], ds[0]
    assert len(a["gt_boxes"]) >= 1 and a["points"].shape[1] == 4
    assert not np.array_equal(a["points"][:10], b["points"][:10])          # a new augmentation each epoch
    ds2 = build(ds_cfg, DATASETS)
    np.testing.assert_array_equal(ds2[0]["points"], a["points"])            # ... reproducible under the seed
    assert build(cfg["val_evaluator"].to_dict(), METRICS).primary == "kitti/mAP_3d_moderate_R40"
