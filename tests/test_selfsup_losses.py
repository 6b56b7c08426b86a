"""Partially Huberized CE (eq. 5.1) and mixup (eq. 5.2)."""
import math

import pytest
import torch
import torch.nn.functional as F

from lidar3d.registry import LOSSES, build
from lidar3d.selfsup.robust_losses import (MixupClassification, partially_huberized_bce_with_logits,
                                           partially_huberized_nll)


def test_phce_pieces_and_continuity():
    tau = 5.0
    p = torch.linspace(0.01, 0.99, 99, dtype=torch.float64)
    l = partially_huberized_nll(p, tau)
    above = p > 1 / tau
    assert torch.allclose(l[above], -torch.log(p[above]))
    below = ~above
    assert torch.allclose(l[below], -tau * p[below] + math.log(tau) + 1)
    # linear below: constant slope -tau
    d = torch.diff(l[below]) / torch.diff(p[below])
    assert torch.allclose(d, torch.full_like(d, -tau))
    eps = 1e-7
    left = partially_huberized_nll(torch.tensor(1 / tau - eps, dtype=torch.float64), tau)
    right = partially_huberized_nll(torch.tensor(1 / tau + eps, dtype=torch.float64), tau)
    assert abs(float(left - right)) < 1e-5 and abs(float(left) - math.log(tau)) < 1e-5


def test_phce_logits_matches_probability_form_and_bounds_gradient():
    logits = torch.linspace(-8, 8, 41, dtype=torch.float64, requires_grad=True)
    ones = torch.ones_like(logits)
    loss = partially_huberized_bce_with_logits(logits, ones)
    assert torch.allclose(loss, partially_huberized_nll(torch.sigmoid(logits), 5.0))
    loss.sum().backward()
    # d/dz of -tau*sigmoid(z) is bounded by tau/4; of -log sigmoid(z) by 1
    assert logits.grad.abs().max() <= 5.0 / 4 + 1e-9
    lneg = partially_huberized_bce_with_logits(logits.detach(), torch.zeros_like(logits))
    assert torch.allclose(lneg, partially_huberized_nll(1 - torch.sigmoid(logits.detach()), 5.0))


def test_phce_module_ignores_negative_targets():
    mod = build(dict(type="PartiallyHuberizedBCE", tau=5.0), LOSSES)
    logits = torch.tensor([2.0, -1.0, 3.0])
    target = torch.tensor([1.0, 0.0, -1.0])
    expected = partially_huberized_bce_with_logits(logits[:2], target[:2]).mean()
    assert torch.allclose(mod(logits, target), expected)
    with pytest.raises(ValueError):
        build(dict(type="PartiallyHuberizedBCE", tau=0.5), LOSSES)


def test_mixup_lambda_one_equals_plain_loss():
    torch.manual_seed(0)
    net = torch.nn.Linear(4, 1)
    x = torch.randn(16, 4)
    y = (torch.rand(16) > 0.5).long()
    y[3] = -1
    mix = MixupClassification(weight=0.7, alpha=0.2)
    got = mix(lambda t: net(t).squeeze(-1), x, y, lam=1.0)
    v = y >= 0
    plain = F.binary_cross_entropy_with_logits(net(x[v]).squeeze(-1), y[v].float())
    assert torch.allclose(got, 0.7 * plain)
    mixed = mix(lambda t: net(t).squeeze(-1), x, y, lam=0.5)
    assert not torch.allclose(mixed, 0.7 * plain)
