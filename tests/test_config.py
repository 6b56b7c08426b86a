"""Config: .py and .yaml files, multi-level _base_, _delete_, dotted overrides, dump round trip, errors."""
import textwrap

import pytest

from lidar3d.config import Config, ConfigError, check_keys, parse_value


def write(path, text):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(textwrap.dedent(text))
    return str(path)


@pytest.fixture
def tree(tmp_path):
    write(tmp_path / "_base_" / "runtime.py", """
        seed = 0
        default_hooks = dict(logger=dict(type='LoggerHook', interval=10))
        """)
    write(tmp_path / "_base_" / "model.py", """
        _base_ = './runtime.py'
        model = dict(type='Seg', backbone=dict(type='MinkUNet', depth=18, channels=[32, 64]),
                     head=dict(type='SegHead', num_classes=20, loss=dict(type='CE', weight=1.0)))
        train_pipeline = [dict(type='Load'), dict(type='Flip', p=0.5)]
        """)
    write(tmp_path / "_base_" / "schedule.yaml", """
        optimizer: {type: AdamW, lr: 0.001, weight_decay: 0.01}
        train_cfg: {by_epoch: true, max_epochs: 40}
        """)
    return tmp_path


def test_multi_level_base_and_yaml(tree):
    path = write(tree / "exp" / "child.py", """
        _base_ = ['../_base_/model.py', '../_base_/schedule.yaml']
        model = dict(backbone=dict(depth=34))
        optimizer = dict(lr=0.002)
        seed = 3
        """)
    cfg = Config.fromfile(path)
    assert cfg.model.backbone.depth == 34 and cfg.model.backbone.channels == [32, 64]  # merged, child wins
    assert cfg.model.head.num_classes == 20
    assert cfg.optimizer == dict(type="AdamW", lr=0.002, weight_decay=0.01)
    assert cfg.default_hooks.logger.interval == 10  # two levels up
    assert cfg.seed == 3 and cfg["train_cfg"]["max_epochs"] == 40
    assert "_base_" not in cfg


def test_yaml_child_with_py_base(tree):
    path = write(tree / "c.yaml", """
        _base_: _base_/model.py
        model: {head: {num_classes: 5}}
        """)
    cfg = Config.fromfile(path)
    assert cfg.model.head.num_classes == 5 and cfg.model.backbone.depth == 18


def test_delete_replaces_instead_of_merging(tree):
    path = write(tree / "d.py", """
        _base_ = '_base_/model.py'
        model = dict(head=dict(_delete_=True, type='OtherHead', channels=8))
        """)
    cfg = Config.fromfile(path)
    assert cfg.model.head == dict(type="OtherHead", channels=8)
    assert cfg.model.backbone.depth == 18


def test_delete_in_a_later_base_replaces_earlier_bases_key(tree):
    write(tree / "_base_" / "iter_schedule.py", """
        train_cfg = dict(_delete_=True, by_epoch=False, max_iters=100)
        """)
    path = write(tree / "e.py", """
        _base_ = ['_base_/model.py', '_base_/schedule.yaml', '_base_/iter_schedule.py']
        train_cfg = dict(val_interval=10)
        """)
    cfg = Config.fromfile(path)
    assert cfg.train_cfg == dict(by_epoch=False, max_iters=100, val_interval=10)  # no max_epochs from schedule.yaml
    assert cfg.optimizer.lr == 0.001 and "_delete_" not in repr(cfg.to_dict())
    # used on its own, the base with the mark loads without it
    alone = Config.fromfile(str(tree / "_base_" / "iter_schedule.py"))
    assert alone.train_cfg == dict(by_epoch=False, max_iters=100)


def test_dotlist_overrides_with_literals_and_list_indices(tree):
    cfg = Config.fromfile(str(tree / "_base_" / "model.py"))
    cfg.merge_from_dotlist(["model.backbone.depth=34", "model.head.loss.weight=1e-3",
                            "train_pipeline.1.type=RandomFlip", "model.backbone.channels=[16, 32]",
                            "seed=None", "default_hooks.logger.type=TextLogger", "train_pipeline.-1.p=True"])
    assert cfg.model.backbone.depth == 34 and cfg.model.head.loss.weight == 1e-3
    assert cfg.train_pipeline[1].type == "RandomFlip" and cfg.train_pipeline[1].p is True
    assert cfg.model.backbone.channels == [16, 32] and cfg.seed is None
    assert cfg.default_hooks.logger.type == "TextLogger"
    assert parse_value("true") is True and parse_value("abc") == "abc" and parse_value("(1, 2)") == (1, 2)


def test_dump_round_trip_is_equal(tree, tmp_path):
    path = write(tree / "e.py", """
        _base_ = ['_base_/model.py', '_base_/schedule.yaml']
        point_cloud_range = (-50.0, -50.0, -5.0, 50.0, 50.0, 3.0)
        names = ('car', 'pedestrian')
        empty = dict()
        """)
    cfg = Config.fromfile(path)
    out = str(tmp_path / "dumped.py")
    cfg.dump(out)
    back = Config.fromfile(out)
    assert back == cfg and back.to_dict() == cfg.to_dict()
    assert isinstance(back.point_cloud_range, tuple)


def test_attribute_and_item_access(tree):
    cfg = Config.fromfile(str(tree / "_base_" / "model.py"))
    assert cfg.model["backbone"].depth == cfg["model"].backbone["depth"] == 18
    cfg.model.backbone.depth = 50
    cfg["new_key"] = dict(a=1)
    assert cfg.model.backbone.depth == 50 and cfg.new_key.a == 1
    with pytest.raises(AttributeError, match="did you mean"):
        cfg.modle


def test_missing_base_names_file(tree):
    path = write(tree / "bad.py", "_base_ = ['_base_/nope.py']\n")
    with pytest.raises(ConfigError, match=r"bad\.py.*nope\.py"):
        Config.fromfile(path)
    with pytest.raises(ConfigError, match="not found"):
        Config.fromfile(str(tree / "does_not_exist.py"))


def test_base_cycle_names_the_chain(tree):
    write(tree / "a.py", "_base_ = 'b.py'\nx = 1\n")
    write(tree / "b.py", "_base_ = 'a.py'\ny = 2\n")
    with pytest.raises(ConfigError, match=r"cycle.*a\.py.*b\.py.*a\.py"):
        Config.fromfile(str(tree / "a.py"))


def test_override_errors_name_the_key(tree):
    cfg = Config.fromfile(str(tree / "_base_" / "model.py"))
    with pytest.raises(ConfigError, match=r"model\.backbone\.detph.*did you mean \['depth'\]"):
        cfg.merge_from_dotlist(["model.backbone.detph=34"])
    with pytest.raises(ConfigError, match=r"train_pipeline\.5.*list of 2"):
        cfg.merge_from_dotlist(["train_pipeline.5.type=X"])
    with pytest.raises(ConfigError, match=r"seed"):
        cfg.merge_from_dotlist(["seed.value=1"])
    with pytest.raises(ConfigError, match="key.path=value"):
        cfg.merge_from_dotlist(["model.backbone.depth"])
    cfg.merge_from_dotlist(["brand_new=1"], allow_new=True)
    assert cfg.brand_new == 1


def test_syntax_and_format_errors_name_file_and_line(tmp_path):
    py = write(tmp_path / "broken.py", "a = 1\nb = dict(\n")
    with pytest.raises(ConfigError, match=r"broken\.py, line \d+"):
        Config.fromfile(py)
    yml = write(tmp_path / "broken.yaml", "a: 1\nb: [1, 2\n")
    with pytest.raises(ConfigError, match=r"broken\.yaml, line \d+"):
        Config.fromfile(yml)
    bad_name = write(tmp_path / "name.py", "a = 1\nb = undefined_name + 1\n")
    with pytest.raises(ConfigError, match=r"name\.py, line 2: NameError"):
        Config.fromfile(bad_name)
    lst = write(tmp_path / "list.yaml", "- 1\n- 2\n")
    with pytest.raises(ConfigError, match="mapping"):
        Config.fromfile(lst)
    txt = write(tmp_path / "c.txt", "a = 1\n")
    with pytest.raises(ConfigError, match="unsupported"):
        Config.fromfile(txt)


def test_check_keys_names_unknown_and_closest():
    with pytest.raises(ConfigError, match=r"train_cfg: unknown key\(s\) \['max_epoch'\].*max_epochs"):
        check_keys(dict(max_epoch=3), ["max_epochs", "by_epoch"], "train_cfg")
