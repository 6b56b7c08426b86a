"""LR schedules and optimizers: values at known iterations, unit conversion, composition, param groups."""
import math

import pytest
import torch
from torch import nn

from lidar3d.engine.optimizers import build_optimizer
from lidar3d.engine.schedulers import ParamScheduler


def lrs(cfgs, total=100, per_epoch=10, by_epoch=True, lr=1.0, opt="SGD"):
    model = nn.Linear(2, 1)
    optim = build_optimizer(dict(type=opt, lr=lr), model)
    sched = ParamScheduler(optim, cfgs, total_iters=total, iters_per_epoch=per_epoch, by_epoch=by_epoch)
    out = []
    for it in range(total):
        sched.step(it)
        out.append(optim.param_groups[0]["lr"])
    return out, optim


def test_exponential_decay_reaches_final_lr():
    out, _ = lrs(dict(type="ExponentialDecay", final_lr=1e-6), total=101, lr=1e-3, by_epoch=False)
    assert out[0] == pytest.approx(1e-3) and out[100] == pytest.approx(1e-6)
    assert out[50] == pytest.approx(math.sqrt(1e-3 * 1e-6))
    # begin in epochs: constant until epoch 2 (iteration 20)
    out, _ = lrs(dict(type="ExponentialDecay", final_factor=0.01, begin=2), total=100)
    assert out[19] == out[0] == 1.0 and out[21] < 1.0


def test_step_in_epochs_and_iterations():
    out, _ = lrs(dict(type="StepLR", milestones=[3, 6], gamma=0.1), total=100)
    assert out[29] == 1.0 and out[30] == pytest.approx(0.1) and out[60] == pytest.approx(0.01)
    out, _ = lrs(dict(type="StepLR", step_size=25, gamma=0.5), total=100, by_epoch=False)
    assert out[24] == 1.0 and out[25] == 0.5 and out[99] == 0.125


def test_cosine_with_warmup_product():
    out, _ = lrs([dict(type="LinearWarmup", start_factor=0.1, end=1), dict(type="CosineAnnealing", eta_min_ratio=0.0)],
                 total=100)
    assert out[0] == pytest.approx(0.1)
    assert out[5] == pytest.approx((0.1 + 0.9 * 0.5) * 0.5 * (1 + math.cos(math.pi * 5 / 99)))
    assert out[50] == pytest.approx(0.5 * (1 + math.cos(math.pi * 50 / 99)))
    assert out[99] == pytest.approx(0.0, abs=1e-12)  # the last iteration trains at eta_min


def test_one_cycle_shape_and_momentum():
    out, optim = lrs(dict(type="OneCycleLR", pct_start=0.4, div_factor=10, final_div_factor=100), total=101,
                     lr=1e-3, by_epoch=False, opt="AdamW")
    assert out[0] == pytest.approx(1e-4)
    assert max(out) == pytest.approx(1e-3) and out.index(max(out)) == 40
    assert out[100] == pytest.approx(1e-3 / 1000)
    assert optim.param_groups[0]["betas"][0] == pytest.approx(0.95)  # back to max momentum at the end


def test_bad_schedules_are_rejected():
    with pytest.raises(ValueError, match="final_lr"):
        lrs(dict(type="ExponentialDecay"))
    with pytest.raises(ValueError, match="end"):
        lrs(dict(type="CosineAnnealing", begin=5, end=2))
    with pytest.raises(KeyError, match="Cosine"):
        lrs(dict(type="Cosine"))


def test_paramwise_weight_decay_groups():
    model = nn.Sequential(nn.Linear(3, 4), nn.BatchNorm1d(4), nn.Linear(4, 1))
    optim = build_optimizer(dict(type="AdamW", lr=1e-3, weight_decay=0.1,
                                 paramwise=dict(norm_decay_mult=0.0, bias_decay_mult=0.5)), model)
    decay = sorted(g["weight_decay"] for g in optim.param_groups)
    assert decay == [0.0, 0.05, 0.1]
    assert sum(len(g["params"]) for g in optim.param_groups) == len(list(model.parameters()))
    with pytest.raises(KeyError, match="norm_mult"):
        build_optimizer(dict(type="AdamW", lr=1e-3, paramwise=dict(norm_mult=0.0)), model)


def test_schedule_is_a_function_of_the_iteration():
    a, _ = lrs(dict(type="OneCycleLR"), total=50, by_epoch=False)
    model = nn.Linear(2, 1)
    optim = torch.optim.SGD(model.parameters(), lr=1.0, momentum=0.9)
    sched = ParamScheduler(optim, dict(type="OneCycleLR"), total_iters=50, iters_per_epoch=10, by_epoch=False)
    sched.step(37)
    assert optim.param_groups[0]["lr"] == a[37]
