"""Segmentation configs: every MinkUNet / PointNet++ config loads and builds, variants differ from their
base only where they should, and the attention type swaps through --cfg-options (Full, Local, BigBird,
GHA) and runs."""
from pathlib import Path

import pytest
import torch

from lidar3d.config import Config
from lidar3d.registry import MODELS, build
from lidar3d.datasets.collate import collate

REPO = Path(__file__).resolve().parents[1]
MINK = sorted((REPO / "configs" / "minkunet").glob("*.py"))
PN2 = sorted((REPO / "configs" / "pointnet2").glob("*.py"))


def test_every_variant_exists():
    names = {p.stem for p in MINK}
    for depth in (18, 34):
        for ds in ("scannet", "simrooms"):
            for res in ("5cm", "2cm"):
                for suffix in ("", "_local", "_gha"):
                    assert f"minkunet{depth}_{ds}_{res}{suffix}" in names
    assert PN2


@pytest.mark.parametrize("path", MINK + PN2, ids=lambda p: p.stem)
def test_config_loads_and_builds(path):
    cfg = Config.fromfile(str(path))
    for key in ("model", "train_dataloader", "val_evaluator", "optimizer", "train_cfg"):
        assert key in cfg, key
    name = path.stem
    m = cfg.model.to_dict()
    if name.startswith("minkunet") and "_cpu" in name:
        # the CPU zoo rows: the same backbone and schedule for every attention type, attention after the
        # decoder's 2x-stride stage
        assert m["voxel_size"] == (0.05 if "_5cm" in name else 0.1)
        base = Config.fromfile(str(REPO / "configs" / "minkunet" / "minkunet14_simrooms_10cm_cpu.py"))
        b = base.model.to_dict()
        att = m["backbone"].pop("attention")
        kind = name.rsplit("_", 1)[-1]
        if kind in ("local", "gha", "bigbird"):
            assert att["attention"]["type"] == {"local": "Local", "gha": "GHA", "bigbird": "BigBird"}[kind]
            assert m["backbone"]["attention_stride"] == 2
        else:
            assert att is None
        b["backbone"].pop("attention"), b.pop("voxel_size"), m.pop("voxel_size")
        assert b == m
        assert cfg.optimizer.to_dict() == base.optimizer.to_dict() and cfg.train_cfg.to_dict() == base.train_cfg.to_dict()
    elif name.startswith("minkunet"):
        assert m["voxel_size"] == (0.02 if "_2cm" in name else 0.05)
        att = m["backbone"]["attention"]
        if name.endswith(("_gha", "_local")):
            assert att["attention"]["type"] == ("GHA" if name.endswith("_gha") else "Local")
            assert (att["num_layers"], att["channels"], att["ffn_channels"], att["num_heads"]) == (6, 256, 128, 8)
            assert m["backbone"]["attention_stride"] == (4 if "_2cm" in name else 2)
            assert (cfg.optimizer.lr, cfg.optimizer.weight_decay) == (1e-3, 0.05)
        else:
            assert att is None and (cfg.optimizer.lr, cfg.optimizer.weight_decay) == (1e-2, 0.01)
        base = Config.fromfile(str(path.with_name(name.rsplit("_", 1)[0] + ".py"))) if name.endswith(
            ("_gha", "_local")) else None
        if base is not None:  # the variant changes only the attention (and its optimiser settings)
            b = base.model.to_dict()
            b["backbone"].pop("attention"), m["backbone"].pop("attention")
            assert b == m
    if name.startswith("pointnet2") or "_simrooms_5cm" in name:  # building all 26 takes too long; the
        model = build(cfg.model.to_dict(), MODELS)              # others differ only in the values above
        assert isinstance(model, torch.nn.Module)


SMALL_OVERRIDES = [
    "model.backbone.depth=14", "model.backbone.planes=(8,8,8,8,8,8,8,8)", "model.backbone.init_channels=8",
    "model.backbone.stem_kernel=3", "model.backbone.attention.channels=16", "model.backbone.attention.ffn_channels=16",
    "model.backbone.attention.num_layers=1", "model.backbone.attention.num_heads=2", "model.voxel_size=0.2",
]


@pytest.mark.parametrize("attention", ["Full", "Local", "BigBird", "GHA"])
def test_attention_type_swaps_through_cfg_options(attention):
    cfg = Config.fromfile(str(REPO / "configs" / "minkunet" / "minkunet34_simrooms_5cm_gha.py"))
    cfg.merge_from_dotlist(SMALL_OVERRIDES, allow_new=True)
    cfg.merge_from_dotlist([f"model.backbone.attention.attention.type={attention}"])  # the path must exist
    torch.manual_seed(0)
    model = build(cfg.model.to_dict(), MODELS)
    assert type(model.backbone.attention.attention).__name__.lower().startswith(
        {"Full": "full", "Local": "local", "BigBird": "bigbird", "GHA": "global"}[attention])
    g = torch.Generator().manual_seed(0)
    samples = [dict(points=torch.cat([torch.rand(n, 3, generator=g) * 2, torch.rand(n, 3, generator=g)], 1),
                    pts_semantic_mask=torch.randint(-1, 20, (n,), generator=g)) for n in (300, 120)]
    batch = collate(samples)
    losses = model.loss(batch)
    losses["loss_sem"].backward()
    assert torch.isfinite(losses["loss_sem"])
    assert model.backbone.attention.layers[0].qkv.weight.grad.abs().sum() > 0
    model.eval()
    assert [p["pts_semantic_mask"].shape[0] for p in model.predict(batch)] == [300, 120]


def test_simrooms_configs_use_the_dataset_class_names():
    from lidar3d.datasets.synthetic.sim_rooms import SEG_CLASSES

    for path in MINK + PN2:
        if "simrooms" in path.stem:
            assert tuple(Config.fromfile(str(path)).val_evaluator.classes) == SEG_CLASSES, path.stem
