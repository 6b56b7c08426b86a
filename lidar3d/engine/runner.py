"""Runner: builds everything a config names and runs the train / validation / test loops.

    cfg = Config.fromfile('configs/...py')
    runner = Runner.from_cfg(cfg)        # model, dataloaders, optimizer, schedule, hooks
    runner.train()                       # epoch- or iteration-based loop with validation
    metrics = runner.test()              # test_dataloader + test_evaluator (default: the val ones)

Top-level config keys read here (see ``docs/config.md``): ``model, train_dataloader,
val_dataloader, test_dataloader, val_evaluator, test_evaluator, optimizer, scheduler, train_cfg,
grad_clip, amp, nan_policy, default_hooks, custom_hooks, seed, deterministic, work_dir, load_from,
resume, custom_imports, find_unused_parameters, sync_bn, device`` (``RUNNER_TYPES``: each value is
checked against its type). Any other top-level key of a config file must be a plain variable that the
file uses (``class_names``, ``train_pipeline``, ...) or start with ``_``; anything else is an error
naming the file and line (``Config.check_top_level``).

Under ``torchrun`` the model is wrapped in DistributedDataParallel, each rank reads its share of
every epoch (:class:`~lidar3d.engine.sampler.TrainSampler`), only rank 0 writes, and evaluation
gathers the metric records of all ranks before computing.
"""
from __future__ import annotations

import copy
import importlib
import os
import signal
import time
import warnings
from typing import Any, Dict, List, Optional, Tuple, Union

import torch
from torch import nn
from torch.utils.data import DataLoader

from ..config import Config, ConfigError, check_keys
from ..config_types import check_keys_types
from ..datasets.collate import collate, move_to
from ..models.contract import Model
from ..registry import DATASETS, HOOKS, METRICS, MODELS, build
from ..utils import dist
from .checkpoint import find_latest, load_checkpoint, load_model_weights, plain, remove_stale_temporaries
from .hooks import CheckpointHook, EvalHook, Hook, LoggerHook, LRSchedulerHook
from .optimizers import build_optimizer
from ..utils.progress import track
from .sampler import EvalSampler, TrainSampler
from .schedulers import ParamScheduler
from .seeded_dataset import SeededDataset
from .seeding import get_rng_state, set_random_seed, set_rng_state
from .stop_request import StopRequest, TrainingInterrupted
from tqdm import tqdm

DATALOADER_TYPES = dict(batch_size=int, num_workers=int, shuffle=bool, dataset=Any, drop_last=bool,
                        pin_memory=bool, persistent_workers=bool, prefetch_factor=Optional[int])
DATALOADER_KEYS = list(DATALOADER_TYPES)
TRAIN_CFG_TYPES = dict(by_epoch=bool, max_epochs=int, max_iters=int, val_interval=int)
TRAIN_CFG_KEYS = list(TRAIN_CFG_TYPES)
#: every top-level key the runner reads, with the type it needs (``Any``: checked where it is built)
RUNNER_TYPES = dict(model=dict, train_dataloader=Optional[dict], val_dataloader=Optional[dict],
                    test_dataloader=Optional[dict], val_evaluator=Optional[Union[dict, list]],
                    test_evaluator=Optional[Union[dict, list]], optimizer=Optional[dict],
                    scheduler=Optional[Union[dict, list]], train_cfg=Optional[dict], grad_clip=Optional[dict],
                    amp=bool, nan_policy=str, default_hooks=Optional[dict], custom_hooks=Optional[list],
                    seed=Optional[int], deterministic=bool, work_dir=Optional[str], load_from=Optional[str],
                    resume=Union[bool, str], custom_imports=Optional[dict], find_unused_parameters=bool,
                    sync_bn=bool, device=Optional[str])
RUNNER_KEYS = list(RUNNER_TYPES)
NAN_POLICIES = ("raise", "skip")


class _LossForward(nn.Module):
    """``forward(batch) = model.loss(batch)``, so DistributedDataParallel sees the training call."""

    def __init__(self, model: nn.Module):
        super().__init__()
        self.model = model

    def forward(self, batch):
        return self.model.loss(batch)


def bf16_matmul_timing(n: int = 512, repeat: int = 5) -> Tuple[float, float]:
    """Median seconds of an ``n^3`` matmul in float32 and under CPU bfloat16 autocast."""
    a, b = torch.randn(n, n), torch.randn(n, n)
    out = []
    for enabled in (False, True):
        times = []
        for _ in range(repeat + 1):
            t0 = time.perf_counter()
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=enabled):
                a @ b
            times.append(time.perf_counter() - t0)
        out.append(sorted(times[1:])[repeat // 2])
    return out[0], out[1]


def default_device() -> str:
    return "cuda" if torch.cuda.is_available() else "cpu"


def parse_losses(losses: Dict[str, Any]) -> Tuple[torch.Tensor, Dict[str, torch.Tensor]]:
    """Sum of the entries whose key starts with ``loss`` (tensor, list of tensors) and all logged terms."""
    if not isinstance(losses, dict):
        raise TypeError(f"model.loss(batch) must return a dict of tensors, got {type(losses).__name__}")
    terms: Dict[str, torch.Tensor] = {}
    for k, v in losses.items():
        if isinstance(v, torch.Tensor):
            terms[k] = v.mean()
        elif isinstance(v, (list, tuple)) and v and all(isinstance(x, torch.Tensor) for x in v):
            terms[k] = sum(x.mean() for x in v)
        elif isinstance(v, (int, float)):
            terms[k] = torch.tensor(float(v))
        else:
            raise TypeError(f"model.loss(batch)['{k}'] is a {type(v).__name__}; expected a tensor or list of tensors")
    loss_keys = [k for k in terms if k.startswith("loss")]
    if not loss_keys:
        raise KeyError(f"model.loss(batch) returned no entry whose key starts with 'loss' (got {sorted(terms)})")
    total = sum(terms[k] for k in loss_keys)
    terms["loss"] = total if "loss" not in terms else terms["loss"]
    return total, terms


class Runner:
    """The training / evaluation loop. Build with :meth:`from_cfg`; the constructor takes the parts."""

    def __init__(self, model: Any, work_dir: str, cfg: Optional[dict] = None,
                 train_dataloader: Optional[dict] = None, val_dataloader: Optional[dict] = None,
                 test_dataloader: Optional[dict] = None, val_evaluator: Any = None, test_evaluator: Any = None,
                 optimizer: Optional[dict] = None, scheduler: Any = None, train_cfg: Optional[dict] = None,
                 grad_clip: Optional[dict] = None, amp: bool = False, nan_policy: str = "raise",
                 default_hooks: Optional[dict] = None, custom_hooks: Optional[List[dict]] = None,
                 seed: Optional[int] = 0, deterministic: bool = False, load_from: Optional[str] = None,
                 resume: Any = False, find_unused_parameters: bool = False, sync_bn: bool = False,
                 device: Optional[str] = None):
        self.cfg = cfg if cfg is not None else {}
        self.device = dist.init_dist_from_env(device or default_device())
        self.rank, self.world_size = dist.get_rank(), dist.get_world_size()
        self.work_dir = os.path.abspath(work_dir)
        self.seed = 0 if seed is None else int(seed)
        set_random_seed(self.seed, deterministic)
        if nan_policy not in NAN_POLICIES:
            raise ConfigError(f"nan_policy must be one of {NAN_POLICIES}, got {nan_policy!r}")
        self.nan_policy = nan_policy
        self.grad_clip = dict(grad_clip) if grad_clip else None
        self.amp, self.amp_dtype = False, torch.float16
        if amp and self.device.type == "cuda":
            self.amp = True                                   # float16 autocast + GradScaler
        elif amp and self.device.type == "cpu":
            fp32_s, bf16_s = bf16_matmul_timing()
            if bf16_s < fp32_s:
                self.amp, self.amp_dtype = True, torch.bfloat16
                self.log(f"amp: bfloat16 autocast on the CPU (a 512^3 matmul: {1e3 * bf16_s:.2f} ms against "
                         f"{1e3 * fp32_s:.2f} ms in float32)")
            else:
                self.log(f"amp: bfloat16 is not faster on this CPU (a 512^3 matmul: {1e3 * bf16_s:.2f} ms against "
                         f"{1e3 * fp32_s:.2f} ms in float32; no native bf16 units), so training stays float32")
        elif amp:
            self.log(f"amp=True has no effect on {self.device}; training in float32")
        self.find_unused_parameters = find_unused_parameters
        self.sync_bn = bool(sync_bn)

        self.model = model.to(self.device) if isinstance(model, nn.Module) else build(model, MODELS).to(self.device)
        if not isinstance(self.model, Model):
            warnings.warn(f"{type(self.model).__name__} lacks loss(batch) or predict(batch) "
                          f"(the model contract, lidar3d.models.contract.Model)")
        self._train_loader_cfg, self._val_loader_cfg = train_dataloader, val_dataloader
        self._test_loader_cfg = test_dataloader or val_dataloader
        self._val_evaluator_cfg = val_evaluator
        self._test_evaluator_cfg = test_evaluator or val_evaluator
        self._optimizer_cfg, self._scheduler_cfg = optimizer, scheduler
        self.train_cfg = dict(train_cfg or {})
        check_keys(self.train_cfg, TRAIN_CFG_KEYS, "train_cfg")
        check_keys_types(self.train_cfg, TRAIN_CFG_TYPES, "train_cfg")
        self.by_epoch = bool(self.train_cfg.get("by_epoch", True))
        self.load_from, self.resume_from = load_from, resume

        # loop state
        self.epoch = 0        # epochs completed (= index of the current epoch while training)
        self.iter = 0         # iterations completed
        self.inner_iter = 0   # batches completed in the current epoch
        self.training = False
        self._in_epoch = False
        self._stop_request = StopRequest()  # replaced by an active one while train() runs
        self._stopped = False
        self.best: Dict[str, Any] = {}
        self.last_metrics: Dict[str, float] = {}
        self.optimizer: Optional[torch.optim.Optimizer] = None
        self.param_scheduler: Optional[ParamScheduler] = None
        self.scaler = None
        self._train_loader: Optional[DataLoader] = None
        self._val_loader: Optional[DataLoader] = None
        self._val_evaluator = None
        self.hooks: List[Hook] = self._build_hooks(default_hooks, custom_hooks)

    # ------------------------------------------------------------------ construction from a config
    @classmethod
    def from_cfg(cls, cfg: Any, device: Optional[str] = None) -> "Runner":
        """Build a runner from a :class:`Config` (or plain dict) following the top-level schema."""
        if not isinstance(cfg, Config):
            cfg = Config(copy.deepcopy(dict(cfg)))
        if cfg.filename:  # a config file: a top-level key nothing reads is a mistake (e.g. train_cgf)
            cfg.check_top_level(RUNNER_KEYS, "the runner")
        check_keys_types(cfg, RUNNER_TYPES, "")
        import_custom_modules(cfg.get("custom_imports"))
        if "model" not in cfg:
            raise ConfigError(f"{cfg.filename or 'config'}: no 'model' key")
        if "type" not in cfg.model:
            raise ConfigError(f"model = {cfg.model.to_dict()!r} has no 'type' (the registered model to build)")
        work_dir = cfg.get("work_dir") or os.path.join(
            "work_dirs", os.path.splitext(os.path.basename(cfg.filename))[0] if cfg.filename else "run")
        runner = cls(
            model=cfg.model.to_dict(), work_dir=work_dir, cfg=cfg,
            train_dataloader=_maybe_dict(cfg.get("train_dataloader")),
            val_dataloader=_maybe_dict(cfg.get("val_dataloader")),
            test_dataloader=_maybe_dict(cfg.get("test_dataloader")),
            val_evaluator=_maybe_dict(cfg.get("val_evaluator")),
            test_evaluator=_maybe_dict(cfg.get("test_evaluator")),
            optimizer=_maybe_dict(cfg.get("optimizer")), scheduler=_maybe_dict(cfg.get("scheduler")),
            train_cfg=_maybe_dict(cfg.get("train_cfg")), grad_clip=_maybe_dict(cfg.get("grad_clip")),
            amp=cfg.get("amp", False), nan_policy=cfg.get("nan_policy", "raise"),
            default_hooks=_maybe_dict(cfg.get("default_hooks")), custom_hooks=_maybe_dict(cfg.get("custom_hooks")),
            seed=cfg.get("seed", 0), deterministic=cfg.get("deterministic", False),
            load_from=cfg.get("load_from"), resume=cfg.get("resume", False),
            find_unused_parameters=cfg.get("find_unused_parameters", False), sync_bn=cfg.get("sync_bn", False),
            device=device or cfg.get("device"))
        return runner

    def _build_hooks(self, default_hooks: Optional[dict], custom_hooks: Optional[List[dict]]) -> List[Hook]:
        defaults: Dict[str, Any] = dict(lr=dict(type="LRSchedulerHook"), eval=dict(type="EvalHook"),
                                        checkpoint=dict(type="CheckpointHook"), logger=dict(type="LoggerHook"))
        for name, hcfg in (default_hooks or {}).items():
            if name not in defaults and not (isinstance(hcfg, dict) and "type" in hcfg):
                raise ConfigError(f"default_hooks.{name}: unknown hook slot (known: {sorted(defaults)}); "
                                  f"give it a 'type' or use custom_hooks")
            if hcfg is None:
                defaults[name] = None
            elif isinstance(hcfg, dict) and "type" not in hcfg and isinstance(defaults.get(name), dict):
                defaults[name] = {**defaults[name], **hcfg}
            else:
                defaults[name] = hcfg
        hooks = []
        for name, hcfg in list(defaults.items()) + [(f"custom_hooks.{i}", h) for i, h in enumerate(custom_hooks or [])]:
            if hcfg is None:
                continue
            hook = hcfg if isinstance(hcfg, Hook) else build(dict(hcfg), HOOKS)
            if isinstance(hcfg, dict) and "priority" in hcfg:
                hook.priority = hcfg["priority"]
            hooks.append(hook)
        return sorted(hooks, key=lambda h: h.priority)  # stable: same priority keeps config order

    def _build_dataset(self, loader_cfg: dict, where: str, test_mode: bool):
        ds_cfg = loader_cfg.get("dataset")
        if ds_cfg is None:
            raise ConfigError(f"{where}.dataset is missing")
        if isinstance(ds_cfg, torch.utils.data.Dataset):
            return ds_cfg
        ds_cfg = dict(ds_cfg)
        if test_mode and "test_mode" not in ds_cfg:
            try:
                return build(dict(ds_cfg, test_mode=True), DATASETS)
            except TypeError:
                pass
        return build(ds_cfg, DATASETS)

    def _check_loader_cfg(self, cfg: dict, where: str) -> dict:
        cfg = dict(cfg)
        check_keys(cfg, DATALOADER_KEYS, where)
        check_keys_types(cfg, DATALOADER_TYPES, where)
        return cfg

    def build_train_dataloader(self) -> DataLoader:
        if self._train_loader_cfg is None:
            raise ConfigError("the config has no train_dataloader")
        cfg = self._check_loader_cfg(self._train_loader_cfg, "train_dataloader")
        dataset = SeededDataset(self._build_dataset(cfg, "train_dataloader", test_mode=False), self.seed)
        sampler = TrainSampler(len(dataset), shuffle=cfg.get("shuffle", True), seed=self.seed,
                               rank=self.rank, world_size=self.world_size)
        num_workers = int(cfg.get("num_workers", 0))
        extra = {}
        if num_workers:
            extra["persistent_workers"] = bool(cfg.get("persistent_workers", False))
            if "prefetch_factor" in cfg:
                extra["prefetch_factor"] = int(cfg["prefetch_factor"])
        return DataLoader(dataset, batch_size=int(cfg.get("batch_size", 1)), sampler=sampler,
                          num_workers=num_workers, collate_fn=collate, drop_last=bool(cfg.get("drop_last", False)),
                          pin_memory=bool(cfg.get("pin_memory", False)) and self.device.type == "cuda",
                          generator=torch.Generator(), **extra)

    def build_eval_dataloader(self, loader_cfg: Optional[dict], where: str) -> DataLoader:
        if loader_cfg is None:
            raise ConfigError(f"the config has no {where}")
        cfg = self._check_loader_cfg(loader_cfg, where)
        dataset = self._build_dataset(cfg, where, test_mode=True)
        sampler = EvalSampler(len(dataset), rank=self.rank, world_size=self.world_size)
        # its own generator: validating (or not) never shifts the training run's torch RNG stream
        gen = torch.Generator()
        gen.manual_seed(self.seed)
        return DataLoader(dataset, batch_size=int(cfg.get("batch_size", 1)), sampler=sampler,
                          num_workers=int(cfg.get("num_workers", 0)), collate_fn=collate, generator=gen,
                          pin_memory=bool(cfg.get("pin_memory", False)) and self.device.type == "cuda")

    @staticmethod
    def build_evaluator(cfg: Any, where: str) -> List[Any]:
        if cfg is None:
            raise ConfigError(f"the config has no {where}")
        cfgs = cfg if isinstance(cfg, (list, tuple)) else [cfg]
        return [c if hasattr(c, "process") else build(dict(c), METRICS) for c in cfgs]

    @property
    def train_dataloader(self) -> DataLoader:
        if self._train_loader is None:
            self._train_loader = self.build_train_dataloader()
        return self._train_loader

    @property
    def can_validate(self) -> bool:
        return self._val_loader_cfg is not None and self._val_evaluator_cfg is not None

    @property
    def primary_metric(self) -> str:
        if self._val_evaluator is None and self._val_evaluator_cfg is not None:
            self._val_evaluator = self.build_evaluator(self._val_evaluator_cfg, "val_evaluator")
        return getattr(self._val_evaluator[0], "primary", "") if self._val_evaluator else ""

    def metric_rule(self, key: str) -> str:
        """'greater' or 'less': whether a larger value of metric ``key`` is better."""
        if key == self.primary_metric:
            return getattr(self._val_evaluator[0], "primary_rule", "greater")
        return "less" if any(w in key.lower() for w in ("loss", "err", "mse", "mae")) else "greater"

    # ------------------------------------------------------------------ small helpers
    @property
    def raw_model(self) -> nn.Module:
        return self.model

    @property
    def epoch_number(self) -> int:
        """1-based number of the epoch being trained (or, between epochs, the one just finished)."""
        return self.epoch + 1 if self._in_epoch else max(self.epoch, 1)

    def current_lr(self) -> float:
        return float(self.optimizer.param_groups[0]["lr"]) if self.optimizer is not None else 0.0

    def log(self, msg: str, console: bool = True) -> None:
        """Print ``msg`` (``console``) and append it, time-stamped, to ``work_dir/log.txt``."""
        if not dist.is_main_process():
            return
        if console:
            tqdm.write(f"[lidar3d] {msg}")
        if os.path.isdir(self.work_dir):
            with open(os.path.join(self.work_dir, "log.txt"), "a") as f:
                f.write(f"{time.strftime('%Y-%m-%d %H:%M:%S')} {msg}\n")

    def call_hook(self, event: str, *args) -> None:
        for h in self.hooks:
            getattr(h, event)(self, *args)

    # ------------------------------------------------------------------ checkpoints
    def checkpoint_state(self) -> Dict[str, Any]:
        """Everything needed to resume exactly; tensors and primitives only."""
        state = dict(
            meta=dict(epoch=self.epoch, iter=self.iter, inner_iter=self.inner_iter, seed=self.seed,
                      world_size=self.world_size, time=time.strftime("%Y-%m-%d %H:%M:%S"), best=plain(self.best)),
            state_dict=self.raw_model.state_dict(),
            rng=get_rng_state(),
            config=plain(self.cfg.to_dict() if hasattr(self.cfg, "to_dict") else dict(self.cfg)),
        )
        if self.optimizer is not None:
            state["optimizer"] = self.optimizer.state_dict()
        if self.param_scheduler is not None:
            state["scheduler"] = self.param_scheduler.state_dict()
        if self.scaler is not None:
            state["scaler"] = self.scaler.state_dict()
        return state

    def resume(self, path: str) -> None:
        """Restore model, optimizer, schedule, scaler, counters and RNG states from ``path``."""
        ckpt = load_checkpoint(path, map_location="cpu")
        load_model_weights(self.raw_model, ckpt, strict=True)
        if "optimizer" in ckpt and self.optimizer is not None:
            self.optimizer.load_state_dict(ckpt["optimizer"])
        if "scheduler" in ckpt and self.param_scheduler is not None:
            self.param_scheduler.load_state_dict(ckpt["scheduler"])
        if "scaler" in ckpt and self.scaler is not None:
            self.scaler.load_state_dict(ckpt["scaler"])
        meta = ckpt.get("meta", {})
        self.epoch, self.iter, self.inner_iter = int(meta.get("epoch", 0)), int(meta.get("iter", 0)), int(meta.get("inner_iter", 0))
        self.best = dict(meta.get("best", {}))
        if int(meta.get("world_size", self.world_size)) != self.world_size and self.inner_iter:
            self.log(f"resuming mid-epoch with {self.world_size} processes from a run with "
                     f"{meta.get('world_size')}: the rest of this epoch will not match the original run")
        if "rng" in ckpt:
            set_rng_state(ckpt["rng"])
        self.log(f"resumed from {path} at epoch {self.epoch}, iteration {self.iter} (batch {self.inner_iter} of the epoch)")

    def _resolve_resume(self) -> Optional[str]:
        r = self.resume_from
        if not r:
            return None
        if r is True or r == "auto":
            path = find_latest(self.work_dir)
            if path is None:
                self.log(f"resume: no latest.pth in {self.work_dir}; starting from scratch")
            return path
        if not os.path.isfile(r):
            raise FileNotFoundError(f"resume: checkpoint not found: {r}")
        return r

    # ------------------------------------------------------------------ training
    def _setup_training(self) -> None:
        loader = self.train_dataloader
        self.iters_per_epoch = len(loader)
        if self.iters_per_epoch == 0:
            raise ValueError("train_dataloader yields no batch (dataset smaller than batch_size with drop_last?)")
        if self.by_epoch:
            if "max_epochs" not in self.train_cfg:
                raise ConfigError("train_cfg.max_epochs is required when by_epoch=True")
            self.max_epochs = int(self.train_cfg["max_epochs"])
            self.max_iters = self.max_epochs * self.iters_per_epoch
        else:
            if "max_iters" not in self.train_cfg:
                raise ConfigError("train_cfg.max_iters is required when by_epoch=False")
            self.max_iters = int(self.train_cfg["max_iters"])
            self.max_epochs = -(-self.max_iters // self.iters_per_epoch)
        self.optimizer = build_optimizer(self._optimizer_cfg, self.model)
        self.param_scheduler = ParamScheduler(self.optimizer, self._scheduler_cfg, total_iters=self.max_iters,
                                              iters_per_epoch=self.iters_per_epoch, by_epoch=self.by_epoch)
        if self.amp and self.device.type == "cuda":
            self.scaler = torch.amp.GradScaler("cuda")
        if self.load_from:
            load_model_weights(self.raw_model, self.load_from, strict=False)
            self.log(f"loaded weights from {self.load_from}")
        path = self._resolve_resume()
        if path:
            self.resume(path)
        if dist.is_dist():
            if self.sync_bn:
                if self.device.type != "cuda":
                    raise ConfigError("sync_bn=True needs CUDA (torch's SyncBatchNorm has no CPU kernel)")
                self.model = nn.SyncBatchNorm.convert_sync_batchnorm(self.model)
            ids = [self.device.index] if self.device.type == "cuda" else None
            self.ddp_model = nn.parallel.DistributedDataParallel(
                _LossForward(self.model), device_ids=ids, find_unused_parameters=self.find_unused_parameters)
        else:
            self.ddp_model = None
        if dist.is_main_process():
            os.makedirs(self.work_dir, exist_ok=True)
            stale = remove_stale_temporaries(self.work_dir)
            if stale:
                self.log(f"removed {stale} temporary checkpoint file(s) that an interrupted save left in {self.work_dir}")
            if isinstance(self.cfg, Config):
                name = os.path.basename(self.cfg.filename) if self.cfg.filename else "config.py"
                self.cfg.dump(os.path.join(self.work_dir, os.path.splitext(name)[0] + ".py"))

    def train(self) -> nn.Module:
        """Run the configured loop to the end; returns the trained model."""
        self._setup_training()
        done = self.epoch >= self.max_epochs and not self.inner_iter if self.by_epoch else self.iter >= self.max_iters
        if done:
            where = (f"epoch {self.epoch} of {self.max_epochs}" if self.by_epoch
                     else f"iteration {self.iter} of {self.max_iters}")
            key = "train_cfg.max_epochs" if self.by_epoch else "train_cfg.max_iters"
            self.log(f"the run in {self.work_dir} is already finished ({where}); nothing to train "
                     f"(raise {key} to continue it)")
        self.training, self._stopped = True, False
        self.call_hook("before_run")
        self.model.train()
        loader = self.train_dataloader
        with StopRequest() as self._stop_request:
            # An epoch loop also finishes an epoch whose batches were all done before a resume (its
            # validation and checkpoint were still to come); an iteration loop stops at max_iters.
            while not self._stopped and (self.epoch < self.max_epochs if self.by_epoch else self.iter < self.max_iters):
                self._train_epoch(loader)
            if self._stopped:
                self._stop_cleanly()
        self.call_hook("after_run")
        self.training = False
        dist.barrier()
        return self.model

    def _train_epoch(self, loader: DataLoader) -> None:
        sampler: TrainSampler = loader.sampler
        sampler.set_epoch(self.epoch)
        loader.dataset.set_epoch(self.epoch)
        loader.generator.manual_seed(self.seed * 100003 + self.epoch)
        if self.inner_iter:
            sampler.skip(self.inner_iter * loader.batch_size)
        self._in_epoch = True
        self.call_hook("before_train_epoch")
        for batch in loader:
            if self.iter >= self.max_iters:
                break
            idx = self.inner_iter
            self.call_hook("before_train_iter", idx, batch)
            outputs = self.train_step(batch)
            self.iter += 1
            self.inner_iter += 1
            self.call_hook("after_train_iter", idx, batch, outputs)
            if dist.any_across_ranks(self._stop_request.requested, self.device):
                self._stopped = True
                break
        if self.inner_iter >= self.iters_per_epoch and not self._stopped:  # a complete epoch (iteration loops may stop inside one)
            self.epoch += 1
            self.inner_iter = 0
            self._in_epoch = False
            self.call_hook("after_train_epoch")
        self._in_epoch = False

    def _stop_cleanly(self) -> None:
        """After a stop signal: let the hooks save (``after_interrupt``), then raise TrainingInterrupted."""
        self.call_hook("after_interrupt")
        self.training = False
        name = self._stop_request.name or "a stop signal on another rank"
        where = f"iteration {self.iter} (epoch {self.epoch + 1}, batch {self.inner_iter})"
        self.log(f"stopped by {name} after {where}; continue with --resume")
        raise TrainingInterrupted(self._stop_request.signum or signal.SIGTERM, self.iter)

    def train_step(self, batch: Dict[str, Any]) -> Dict[str, float]:
        """Forward, loss check, backward, clip, step; returns the logged values as floats."""
        batch = move_to(batch, self.device)
        with torch.autocast(device_type=self.device.type, dtype=self.amp_dtype, enabled=self.amp):
            losses = self.ddp_model(batch) if self.ddp_model is not None else self.model.loss(batch)
        total, terms = parse_losses(losses)
        names = list(terms)
        values = torch.stack([terms[k].detach().float() for k in names]).cpu().tolist()
        log_vars = dict(zip(names, values))
        finite = all(v == v and abs(v) != float("inf") for k, v in log_vars.items() if k.startswith("loss"))
        self.optimizer.zero_grad(set_to_none=True)
        if dist.any_across_ranks(not finite, self.device):
            where = (f"non-finite loss at iteration {self.iter + 1} (epoch {self.epoch + 1}, batch "
                     f"{self.inner_iter + 1}): " + ", ".join(f"{k}={v}" for k, v in log_vars.items()))
            if self.nan_policy == "raise":
                raise FloatingPointError(where + " -- set nan_policy='skip' to skip such steps")
            self.log(where + "; step skipped (nan_policy='skip')")
            log_vars = {k: v for k, v in log_vars.items() if not k.startswith("loss")}
            log_vars["skipped"] = 1.0
            return log_vars
        if self.scaler is not None:
            self.scaler.scale(total).backward()
        else:
            total.backward()
        if self.grad_clip:
            if self.scaler is not None:
                self.scaler.unscale_(self.optimizer)
            params = [p for g in self.optimizer.param_groups for p in g["params"] if p.grad is not None]
            log_vars["grad_norm"] = float(nn.utils.clip_grad_norm_(params, **self.grad_clip))
        if self.scaler is not None:
            self.scaler.step(self.optimizer)
            self.scaler.update()
        else:
            self.optimizer.step()
        return log_vars

    # ------------------------------------------------------------------ evaluation
    def _evaluate(self, loader: DataLoader, metrics: List[Any], desc: str = "eval") -> Dict[str, float]:
        was_training = self.model.training
        self.model.eval()
        for m in metrics:
            m.reset()
        with torch.no_grad():
            for batch in track(loader, desc, enabled=dist.is_main_process()):
                with torch.autocast(device_type=self.device.type, dtype=self.amp_dtype, enabled=self.amp):
                    preds = self.raw_model.predict(move_to(batch, self.device))
                for m in metrics:
                    m.process(preds, batch)
        out: Dict[str, float] = {}
        for m in metrics:
            gathered = dist.all_gather_object(m.results)
            results = [r for part in gathered for r in part]
            out.update({k: float(v) for k, v in m.compute(results).items()})
            m.reset()
        self.model.train(was_training)
        return out

    def val(self) -> Dict[str, float]:
        """Validate with ``val_dataloader`` / ``val_evaluator``; hooks see the metrics (``after_val``)."""
        if self._val_loader is None:
            self._val_loader = self.build_eval_dataloader(self._val_loader_cfg, "val_dataloader")
        if self._val_evaluator is None:
            self._val_evaluator = self.build_evaluator(self._val_evaluator_cfg, "val_evaluator")
        metrics = self._evaluate(self._val_loader, self._val_evaluator, "val")
        self.last_metrics = metrics
        self.call_hook("after_val", metrics)
        return metrics

    def test(self, checkpoint: Optional[str] = None) -> Dict[str, float]:
        """Evaluate ``checkpoint`` (or the current weights) on the test split; returns the metrics."""
        if checkpoint:
            load_model_weights(self.raw_model, checkpoint, strict=True)
        loader = self.build_eval_dataloader(self._test_loader_cfg, "test_dataloader (or val_dataloader)")
        evaluator = self.build_evaluator(self._test_evaluator_cfg, "test_evaluator (or val_evaluator)")
        return self._evaluate(loader, evaluator, "test")


def _maybe_dict(v: Any) -> Any:
    if hasattr(v, "to_dict"):
        return v.to_dict()
    if isinstance(v, list):
        return [x.to_dict() if hasattr(x, "to_dict") else x for x in v]
    return v


def import_custom_modules(spec: Any) -> None:
    """``custom_imports = dict(imports=['my_pkg.my_part'], allow_failed_imports=False)``: import modules
    that register parts living outside lidar3d."""
    if not spec:
        return
    spec = dict(spec)
    check_keys(spec, ["imports", "allow_failed_imports"], "custom_imports")
    names = spec.get("imports", [])
    for name in [names] if isinstance(names, str) else names:
        try:
            importlib.import_module(name)
        except ImportError as err:
            if not spec.get("allow_failed_imports", False):
                raise ImportError(f"custom_imports: cannot import '{name}': {err}") from err
            warnings.warn(f"custom_imports: failed to import '{name}': {err}")
