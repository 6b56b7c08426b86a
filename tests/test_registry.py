"""Registry: register / build, defaults, parts building their sub-parts, unknown types, duplicates."""
import pytest

from lidar3d.registry import BACKBONES, HEADS, HOOKS, MODELS, OPTIMIZERS, SCHEDULERS, Registry, build


def test_register_and_build_with_defaults():
    reg = Registry("toys")

    @reg.register()
    class Box:
        def __init__(self, size, colour="red"):
            self.size, self.colour = size, colour

    reg.register(name="make_pair", obj=lambda a, b=2: (a, b))
    box = build(dict(type="Box", size=3), reg, colour="blue")
    assert (box.size, box.colour) == (3, "blue")
    assert build(dict(type="Box", size=3, colour="green"), reg, colour="blue").colour == "green"  # cfg wins
    assert build(dict(type="make_pair", a=1), reg) == (1, 2)
    assert "Box" in reg and reg.keys() == ["Box", "make_pair"]
    assert build(None, reg) is None


def test_build_does_not_mutate_the_config():
    reg = Registry("toys")
    reg.register(name="f", obj=lambda **kw: kw)
    cfg = dict(type="f", x=dict(y=1))
    out = build(cfg, reg)
    out["x"]["y"] = 2
    assert cfg == dict(type="f", x=dict(y=1))


def test_nested_build_passes_inferred_channels():
    backbones, heads, models = Registry("b"), Registry("h"), Registry("m")

    @backbones.register()
    class Net:
        def __init__(self, width):
            self.out_channels = 2 * width

    @heads.register()
    class Head:
        def __init__(self, in_channels, num_classes):
            self.in_channels, self.num_classes = in_channels, num_classes

    @models.register()
    class Detector:
        def __init__(self, backbone, head):
            self.backbone = build(backbone, backbones)
            self.head = build(head, heads, in_channels=self.backbone.out_channels)

    det = build(dict(type="Detector", backbone=dict(type="Net", width=8), head=dict(type="Head", num_classes=3)), models)
    assert det.head.in_channels == 16 and det.head.num_classes == 3


def test_unknown_type_names_registry_and_suggests():
    reg = Registry("backbones_test")
    for name in ("MinkUNet14", "MinkUNet34", "PointNet2SSG"):
        reg.register(name=name, obj=dict)
    with pytest.raises(KeyError) as err:
        build(dict(type="MinkUnet34"), reg)
    msg = str(err.value)
    assert "backbones_test" in msg and "'MinkUNet34'" in msg and "did you mean" in msg


def test_duplicate_raises_unless_forced():
    reg = Registry("dups")

    @reg.register(name="A")
    class A1:
        pass

    with pytest.raises(KeyError, match="already registered"):
        @reg.register(name="A")
        class A2:
            pass

    @reg.register(name="A", force=True)
    class A3:
        pass

    assert reg.get("A") is A3
    reg.register(name="A", obj=A3)  # re-registering the same object is harmless


def test_unknown_key_and_bad_cfg_errors():
    reg = Registry("strict")

    @reg.register()
    class Part:
        def __init__(self, depth=18):
            self.depth = depth

    with pytest.raises(TypeError, match=r"strict\.Part: unknown config key\(s\) \['detph'\]"):
        build(dict(type="Part", detph=34), reg)
    with pytest.raises(TypeError, match="'type' key"):
        build(dict(depth=3), reg)
    with pytest.raises(TypeError, match="'type' key"):
        build("Part", reg)


def test_project_registries_hold_engine_parts():
    assert {"Adam", "AdamW", "SGD"} <= set(OPTIMIZERS.keys())
    assert {"OneCycleLR", "ExponentialDecay", "CosineAnnealing", "StepLR", "LinearWarmup"} <= set(SCHEDULERS.keys())
    assert {"LoggerHook", "CheckpointHook", "EvalHook", "LRSchedulerHook"} <= set(HOOKS.keys())
    assert MODELS.name == "models" and BACKBONES.name == "backbones" and HEADS.name == "heads"
