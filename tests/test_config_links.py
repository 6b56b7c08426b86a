"""Config variables stay linked until build: an override of a variable reaches every key derived from
it; an override may add an argument the part accepts; a typo'd top-level key or a wrong type is an
error naming the file, line or key."""
from pathlib import Path

import pytest

from lidar3d.config import Config, ConfigError
from lidar3d.engine import Runner
from lidar3d.engine.optimizers import build_optimizer

REPO = Path(__file__).resolve().parents[1]


def _strings(node, path=""):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _strings(v, f"{path}.{k}" if path else str(k))
    elif isinstance(node, (list, tuple)):
        for i, v in enumerate(node):
            yield from _strings(v, f"{path}.{i}")
    elif isinstance(node, str):
        yield path, node


@pytest.mark.parametrize("config,default", [
    ("centerpoint/centerpoint_voxelnet_kitti.py", "data/kitti"),
    ("centerpoint/centerpoint_voxelnet_nuscenes.py", "data/nuscenes"),
    ("minkunet/minkunet18_scannet_5cm.py", "data/scannet"),
    ("3detr/3detr_scannet.py", "data/scannet"),
    ("centerpoint/centerpoint_voxelnet_jrdb.py", "data/jrdb"),
    ("lidar2d/drow_t1_jrdb.py", "data/jrdb"),
    ("lidar2d/drow_t1_drow.py", "data/DROWv2-data"),
])
def test_data_root_alone_repoints_the_whole_config(config, default):
    cfg = Config.fromfile(str(REPO / "configs" / config))
    before = [p for p, v in _strings(cfg.to_dict()) if default in v and p != "data_root"]
    assert before, "the config derives no path from data_root"
    cfg.merge_from_dotlist(["data_root=/mnt/elsewhere"])
    after = dict(_strings(cfg.to_dict()))
    assert not [p for p, v in after.items() if default in v], "a path still points at the default root"
    assert all(after[p].startswith("/mnt/elsewhere") for p in before), {p: after[p] for p in before}


def test_pipeline_variable_reaches_the_dataloader():
    cfg = Config.fromfile(str(REPO / "configs/minkunet/minkunet14_simrooms_10cm_cpu.py"))
    assert cfg.train_dataloader.dataset.pipeline[0].min_points == 20000
    cfg.merge_from_dotlist(["train_pipeline.0.min_points=5000", "model.backbone.depth=18"])
    assert cfg.train_pipeline[0].min_points == 5000
    assert cfg.train_dataloader.dataset.pipeline[0].min_points == 5000
    assert cfg.model.backbone.depth == 18        # earlier and later overrides survive the re-run
    cfg.merge_from_dotlist(["train_pipeline.1.seed=3"])
    assert cfg.train_dataloader.dataset.pipeline[0].min_points == 5000
    assert cfg.train_dataloader.dataset.pipeline[1].seed == 3


def test_alias_follows_its_source_and_a_derived_key_changes_alone(tmp_path):
    path = tmp_path / "c.py"
    path.write_text("model = dict(type='ToyMLP')\nval_dataloader = dict(batch_size=2, dataset=dict(type='X'))\n"
                    "test_dataloader = val_dataloader\n")
    cfg = Config.fromfile(str(path)).merge_from_dotlist(["val_dataloader.batch_size=3"])
    assert cfg.test_dataloader.batch_size == 3
    cfg = Config.fromfile(str(path)).merge_from_dotlist(["test_dataloader.batch_size=5"])
    assert (cfg.val_dataloader.batch_size, cfg.test_dataloader.batch_size) == (2, 5)


def test_a_child_variable_reaches_the_keys_its_base_derives():
    cfg = Config.fromfile(str(REPO / "configs/centerpoint/centerpoint_voxelnet_jrdb_nusgrid.py"))
    wide = [-51.2, -51.2, -5.0, 51.2, 51.2, 3.0]
    assert cfg.point_cloud_range == wide and cfg.model.backbone.point_cloud_range == wide
    for key in ("train_dataloader", "val_dataloader", "test_dataloader"):
        ranges = [t["point_cloud_range"] for t in cfg[key].dataset.pipeline if "point_cloud_range" in t]
        assert ranges and all(r == wide for r in ranges), key
    assert cfg.test_dataloader.dataset.split == "thesis_test"       # the merged val_dataloader, not a part


def test_an_override_that_reaches_nothing_is_an_error(tmp_path):
    path = tmp_path / "c.py"
    path.write_text("_unused = 3\n_used = 4\nmodel = dict(type='ToyMLP', hidden=_used)\n")
    with pytest.raises(ConfigError, match=r"override '_unused': nothing in the config uses the private variable"):
        Config.fromfile(str(path)).merge_from_dotlist(["_unused=5"])
    assert Config.fromfile(str(path)).merge_from_dotlist(["_used=5"]).model.hidden == 5


def test_an_override_may_add_an_argument_the_part_accepts():
    cfg = Config.fromfile(str(REPO / "configs/centerpoint/centerpoint_voxelnet_kitti.py"))
    cfg.merge_from_dotlist(["test_evaluator.result_dir=/tmp/kitti_results"])
    assert cfg.test_evaluator.result_dir == "/tmp/kitti_results"
    with pytest.raises(ConfigError, match=r"test_evaluator\.result_dri.*KittiMetric takes no argument.*result_dir"):
        cfg.merge_from_dotlist(["test_evaluator.result_dri=/tmp/x"])
    with pytest.raises(ConfigError, match=r"train_cfg\.max_epoch.*does not exist.*max_epochs"):
        cfg.merge_from_dotlist(["train_cfg.max_epoch=3"])     # no type: no constructor to accept it


def _toy_file(tmp_path, extra=""):
    path = tmp_path / "toy.py"
    path.write_text(
        "_base_ = []\nhidden = 8\n_note = 'private variables are fine'\n"
        "model = dict(type='ToyMLP', hidden=hidden)\n"
        "train_dataloader = dict(batch_size=4, dataset=dict(type='ToyRegression', num=16))\n"
        "optimizer = dict(type='Adam', lr=1e-2)\n"
        "train_cfg = dict(by_epoch=True, max_epochs=1)\namp = False\n" + extra)
    return path


def test_typo_in_a_top_level_key_names_file_line_and_suggestion(tmp_path):
    import _engine_toys  # noqa: F401  (registers ToyMLP, ToyRegression)

    Runner.from_cfg(Config.fromfile(str(_toy_file(tmp_path))), device="cpu")
    path = _toy_file(tmp_path, "train_cgf = dict(max_epochs=100)\n")
    with pytest.raises(ConfigError, match=r"toy\.py, line 9: unknown top-level key 'train_cgf'; did you mean 'train_cfg'"):
        Runner.from_cfg(Config.fromfile(str(path)), device="cpu")


@pytest.mark.parametrize("override,message", [
    ("train_dataloader.batch_size=2.5", r"train_dataloader\.batch_size = 2\.5 is a float, expected int"),
    ("train_cfg.max_epochs=one", r"train_cfg\.max_epochs = 'one' is a str, expected int"),
    ("model=5", r"model = 5 is a int, expected dict"),
    ("amp=yes", r"amp = 'yes' is a str, expected bool"),
])
def test_wrong_types_name_key_value_and_expected_type(tmp_path, override, message):
    import _engine_toys  # noqa: F401

    cfg = Config.fromfile(str(_toy_file(tmp_path))).merge_from_dotlist([override])
    with pytest.raises(ConfigError, match=message):
        Runner.from_cfg(cfg, device="cpu").build_train_dataloader()


def test_wrong_type_of_a_built_part_names_the_argument(tmp_path):
    import _engine_toys  # noqa: F401

    cfg = Config.fromfile(str(_toy_file(tmp_path))).merge_from_dotlist(["optimizer.lr=abc"])
    runner = Runner.from_cfg(cfg, device="cpu")
    with pytest.raises(ConfigError, match=r"optimizers\.Adam\.lr = 'abc' is a str, expected float"):
        build_optimizer(cfg.optimizer.to_dict(), runner.model)
    from lidar3d.registry import MODELS, build

    cfg = Config.fromfile(str(REPO / "configs/minkunet/minkunet14_simrooms_10cm_cpu.py"))
    cfg.merge_from_dotlist(["model.backbone.depth=14.5"])
    with pytest.raises(ConfigError, match=r"backbones\.MinkUNet\.depth = 14\.5 is a float, expected int"):
        build(cfg.model.to_dict(), MODELS)


def test_dumped_config_keeps_its_variables_legal(tmp_path):
    import _engine_toys  # noqa: F401

    cfg = Config.fromfile(str(_toy_file(tmp_path)))
    cfg.dump(str(tmp_path / "dumped.py"))
    again = Config.fromfile(str(tmp_path / "dumped.py"))
    assert again.to_dict() == cfg.to_dict()
    Runner.from_cfg(again, device="cpu")          # 'hidden' is a variable of the original file
