"""A short DROW training run on Sim2DLaser lifts AP_0.5 well above the untrained model; DR-SPAAM trains too."""
import pytest
import torch

from lidar3d.datasets.collate import collate
from lidar3d.registry import DATASETS, METRICS, MODELS, build

SMALL = dict(channels=((16, 16, 32), (32, 32, 64), (64, 32)), cutout=dict(num_points=32), dropout=0.0,
             train_crop=48)


def _data(split, n, num_scans):
    return build(dict(type="Sim2DLaser", preset="drow", split=split, num_samples=n, seq_len=40, label_every=4,
                      num_scans=num_scans, seed=0), DATASETS)


def _ap(model, batches):
    model.eval()
    metric = build(dict(type="DistanceAP"), METRICS)
    for b in batches:
        metric.process(model.predict(b), b)
    model.train()
    return metric.evaluate()


def _train(model, data, iters, lr=3e-3):
    g = torch.Generator().manual_seed(0)
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    losses = []
    for _ in range(iters):
        idx = torch.randint(len(data), (8,), generator=g).tolist()
        out = model.loss(collate([data[i] for i in idx]))
        loss = out["loss_cls"] + out["loss_reg"]
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    return losses


def test_short_drow_training_beats_untrained():
    torch.manual_seed(0)
    train, val = _data("train", 40, 1), _data("val", 24, 1)
    batches = [collate([val[i] for i in range(j, j + 8)]) for j in range(0, 24, 8)]
    model = build(dict(type="DROW", **SMALL), MODELS)
    before = _ap(model, batches)
    losses = _train(model, train, 60)
    after = _ap(model, batches)
    assert sum(losses[-10:]) < sum(losses[:10])
    assert after["AP_0.5"] > before["AP_0.5"] + 0.06, (before, after)   # reference AP: 0.006 -> 0.095
    assert after["AP_0.3"] > before["AP_0.3"]


def test_dr_spaam_sequence_training_step_reduces_loss():
    torch.manual_seed(0)
    train = _data("train", 16, 3)
    model = build(dict(type="DRSPAAM", window=5, num_frames=3, grad_frames=2, **SMALL), MODELS)
    losses = _train(model, train, 12)
    assert sum(losses[-4:]) < sum(losses[:4])
    for p in model.spaam.parameters():
        assert p.grad is not None and torch.isfinite(p.grad).all()
