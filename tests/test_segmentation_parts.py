"""Cross entropy (ignore index, weights, all-ignored), SegHead, voxel majority labels."""
import pytest
import torch

from lidar3d.registry import HEADS, LOSSES, build
from lidar3d.models.detectors.segmentor import voxel_majority_label


def test_cross_entropy_matches_torch_and_ignores():
    loss = build(dict(type="CrossEntropyLoss"), LOSSES)
    logits = torch.randn(6, 3)
    target = torch.tensor([0, 2, -1, 1, -1, 0])
    keep = target >= 0
    ref = torch.nn.functional.cross_entropy(logits[keep], target[keep])
    assert torch.allclose(loss(logits, target), ref)
    w = build(dict(type="CrossEntropyLoss", class_weight=[1.0, 2.0, 0.5]), LOSSES)
    ref_w = torch.nn.functional.cross_entropy(logits[keep], target[keep], weight=torch.tensor([1.0, 2.0, 0.5]))
    assert torch.allclose(w(logits, target), ref_w)


def test_cross_entropy_all_ignored_is_differentiable_zero():
    loss = build(dict(type="CrossEntropyLoss"), LOSSES)
    logits = torch.randn(4, 3, requires_grad=True)
    out = loss(logits, torch.full((4,), -1))
    out.backward()
    assert out.item() == 0.0 and logits.grad is not None
    assert loss(torch.zeros(0, 3), torch.zeros(0, dtype=torch.long)).item() == 0.0


def test_cross_entropy_rejects_bad_labels():
    loss = build(dict(type="CrossEntropyLoss"), LOSSES)
    with pytest.raises(ValueError, match=r"labels \[3\]"):
        loss(torch.randn(2, 3), torch.tensor([0, 3]))
    with pytest.raises(ValueError, match="class_weight"):
        build(dict(type="CrossEntropyLoss", class_weight=[1.0]), LOSSES)(torch.randn(2, 3), torch.tensor([0, 1]))


def test_seg_head_shapes_and_empty():
    head = build(dict(type="SegHead", channels=(8,), dropout=0.1), HEADS, in_channels=5, num_classes=4)
    assert head(torch.randn(7, 5)).shape == (7, 4)
    empty = head(torch.zeros(0, 5))
    assert empty.shape == (0, 4)
    losses = head.loss(head(torch.randn(7, 5)), torch.tensor([0, 1, 2, 3, -1, 0, 1]))
    assert set(losses) == {"loss_sem"} and losses["loss_sem"].item() > 0


def test_voxel_majority_label():
    vox = torch.tensor([0, 0, 0, 1, 1, 2, 2])
    lab = torch.tensor([2, 2, 1, -1, -1, 0, -1])
    assert voxel_majority_label(vox, lab, 4, 3).tolist() == [2, -1, 0, -1]
