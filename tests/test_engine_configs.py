"""Every training config in configs/ loads, and every part it names is registered under that name.

Catches a renamed class, a typo in a type, or a key the runner does not read (train_cfg, dataloaders)
without building any dataset or model. Configs without a ``model`` (study/analysis configs) are left out.
"""
import glob
import os

import pytest

from lidar3d.config import Config
from lidar3d.engine.runner import DATALOADER_KEYS, TRAIN_CFG_KEYS
from lidar3d.registry import DATASETS, HOOKS, METRICS, MODELS, OPTIMIZERS, SCHEDULERS

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIGS = sorted(p for p in glob.glob(os.path.join(REPO, "configs", "**", "*.py"), recursive=True)
                 if f"{os.sep}_base_{os.sep}" not in p)


def _as_list(v):
    return [] if v is None else [v] if isinstance(v, dict) else list(v)


@pytest.mark.parametrize("path", CONFIGS, ids=[os.path.relpath(p, os.path.join(REPO, "configs")) for p in CONFIGS])
def test_config_names_registered_parts(path):
    cfg = Config.fromfile(path)
    if "model" not in cfg:
        pytest.skip("not a training config (no model)")
    assert cfg.model.type in MODELS, f"model type {cfg.model.type!r}"
    for key in ("train_dataloader", "val_dataloader", "test_dataloader"):
        loader = cfg.get(key)
        if loader is None:
            continue
        unknown = set(loader) - set(DATALOADER_KEYS)
        assert not unknown, f"{key} has keys the runner does not read: {sorted(unknown)}"
        assert loader.dataset.type in DATASETS, f"{key}.dataset.type {loader.dataset.type!r}"
    unknown = set(cfg.get("train_cfg") or {}) - set(TRAIN_CFG_KEYS)
    assert not unknown, f"train_cfg has keys the runner does not read: {sorted(unknown)}"
    if cfg.get("optimizer"):
        assert cfg.optimizer.type in OPTIMIZERS
    for s in _as_list(cfg.get("scheduler")):
        assert s["type"] in SCHEDULERS, f"scheduler type {s['type']!r}"
    for key in ("val_evaluator", "test_evaluator"):
        for m in _as_list(cfg.get(key)):
            assert m["type"] in METRICS, f"{key} type {m['type']!r}"
    hooks = [h for h in (cfg.get("default_hooks") or {}).values() if h and "type" in h]
    for h in hooks + list(cfg.get("custom_hooks") or []):
        assert h["type"] in HOOKS, f"hook type {h['type']!r}"
