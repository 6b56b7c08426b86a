"""tools/train.py end to end on the MinkUNet34 + GHA SimRooms config, shrunk by --cfg-options to a
tiny network and two small rooms: it trains, validates and reports mIoU with per-class IoU."""
import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

SHRINK = [
    "train_dataloader.dataset.num_samples=2", "train_dataloader.dataset.num_points=1500",
    "val_dataloader.dataset.num_samples=1", "val_dataloader.dataset.num_points=1500",
    "train_dataloader.batch_size=2", "val_dataloader.batch_size=1",
    "train_cfg.max_epochs=1", "train_cfg.val_interval=1", "model.voxel_size=0.2",
    "model.backbone.attention.channels=16", "model.backbone.attention.ffn_channels=16",
    "model.backbone.attention.num_layers=1", "model.backbone.attention.num_heads=2",
    "default_hooks.logger.interval=1",
]


def test_train_py_minkunet34_gha_simrooms_reports_miou(tmp_path):
    import torch

    sys.path.insert(0, str(REPO / "tools"))
    try:
        import train
    finally:
        sys.path.pop(0)
    from lidar3d.config import Config

    # the widths are MinkUNet defaults, not config keys (an override would be refused): use a child config
    child = tmp_path / "tiny.py"
    base = REPO / "configs" / "minkunet" / "minkunet34_simrooms_5cm_gha.py"
    child.write_text(f"_base_ = {str(base)!r}\nmodel = dict(backbone=dict(planes=(8, 8, 8, 8, 8, 8, 8, 8), "
                     f"init_channels=8, stem_kernel=3))\n")
    assert Config.fromfile(str(child)).model.backbone.attention.attention.type == "GHA"
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        train.main([str(child), "--work-dir", str(tmp_path / "work"), "--cfg-options", *SHRINK])
    finally:
        torch.set_num_threads(threads)
    records = [json.loads(line) for line in (tmp_path / "work" / "log.jsonl").read_text().splitlines()]
    val = [r for r in records if r.get("mode") == "val"]
    assert val and 0.0 <= val[-1]["mIoU"] <= 1.0 and "acc" in val[-1]
    assert any(k.startswith("IoU/") for k in val[-1])
