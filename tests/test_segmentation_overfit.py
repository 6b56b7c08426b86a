"""MinkUNet14 overfits one labelled room: training mIoU (eval mode, every point) rises above 0.9.

The fast version uses small widths and 10 cm voxels; the slow one the MinkowskiEngine widths at 5 cm.
"""
import pytest
import torch

from lidar3d.registry import MODELS, build
from lidar3d.datasets.collate import collate
from lidar3d.evaluation.seg_metric import SegMetric

from _seg_room import CLASSES, make_room


def _overfit(backbone, voxel_size, steps, lr, check_every):
    torch.manual_seed(0)
    model = build(dict(type="Segmentor", num_classes=len(CLASSES), in_channels=6, voxel_size=voxel_size,
                       backbone=backbone, head=dict(type="SegHead")), MODELS)
    points, labels = make_room(seed=0)
    batch = collate([dict(points=points, pts_semantic_mask=labels)])
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    history = []
    for step in range(1, steps + 1):
        model.train()
        loss = model.loss(batch)["loss_sem"]
        opt.zero_grad()
        loss.backward()
        opt.step()
        if step % check_every == 0:
            model.eval()
            metric = SegMetric(classes=CLASSES)
            metric.process(model.predict(batch), batch)
            history.append(metric.evaluate()["mIoU"])
            if history[-1] > 0.9:
                break
    return history


def test_minkunet14_overfits_one_room_fast():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # tiny matrices: one thread is fastest and robust on a shared machine
    try:
        history = _overfit(dict(type="MinkUNet", depth=14, planes=(8, 16, 16, 16, 16, 16, 8, 8), init_channels=8,
                                stem_kernel=3), voxel_size=0.1, steps=80, lr=1e-2, check_every=10)
    finally:
        torch.set_num_threads(threads)
    assert history[0] < 0.9, history  # it does have to learn
    assert history[-1] > 0.9, history


@pytest.mark.slow
def test_minkunet14_full_width_overfits_one_room_5cm():
    history = _overfit(dict(type="MinkUNet", depth=14), voxel_size=0.05, steps=300, lr=1e-3, check_every=25)
    assert history[-1] > 0.9, history
