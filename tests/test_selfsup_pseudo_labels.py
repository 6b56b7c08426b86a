"""Pseudo-label geometry (thesis 5.3) on a hand-built frame with known person and calibration."""
import math

import numpy as np
import pytest
import torch

from lidar3d.selfsup.cameras import project_points
from lidar3d.selfsup.pseudo_labels import (PseudoLabelConfig, background_mask, generate_pseudo_labels,
                                           label_rates, overlap_ratio,
                                           pseudo_label_targets, select_boxes)

F_PX, W, H = 500.0, 1000, 600
K = torch.tensor([[F_PX, 0, W / 2], [0, F_PX, H / 2], [0, 0, 1.0]])
CAM_HEIGHT = 1.0  # camera 1 m above the laser plane, looking along +x
R = torch.tensor([[0, -1.0, 0], [0, 0, -1.0], [1.0, 0, 0]])
T = torch.eye(4)
T[:3, :3] = R
T[:3, 3] = R @ torch.tensor([0, 0, -CAM_HEIGHT])


def ray_cast(angles, circles, wall_x):
    """Ranges [P] for rays from the origin hitting circles (cx, cy, r) and a wall x = wall_x."""
    d = np.stack([np.cos(angles), np.sin(angles)], 1)
    best = np.where(d[:, 0] > 0, wall_x / np.maximum(d[:, 0], 1e-9), np.inf)
    for cx, cy, r in circles:
        b = d @ np.array([cx, cy])
        disc = b ** 2 - (cx ** 2 + cy ** 2 - r ** 2)
        t = b - np.sqrt(np.maximum(disc, 0))
        best = np.where((disc >= 0) & (t > 0) & (t < best), t, best)
    return best


def person_box(cx, cy, ground=-0.3, height=1.7, half_width=0.3):
    """Image box [4] of an upright person box around (cx, cy) from projecting its corners."""
    xs, ys, zs = [cx - 0.15, cx + 0.15], [cy - half_width, cy + half_width], [ground, ground + height]
    corners = torch.tensor([[x, y, z] for x in xs for y in ys for z in zs])
    uv, _ = project_points(corners, K, T)
    return torch.tensor([uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max()])


@pytest.fixture
def frame():
    angles = np.radians(np.arange(-45, 45, 0.25))
    person = (4.0, 0.5)
    legs = [(person[0], person[1] - 0.15, 0.07), (person[0], person[1] + 0.15, 0.07)]
    ranges = ray_cast(angles, legs, wall_x=8.0)
    return torch.tensor(ranges, dtype=torch.float32), torch.tensor(angles, dtype=torch.float32), person


def test_centre_estimated_within_10cm(frame):
    ranges, angles, person = frame
    box = person_box(*person)[None]
    out = generate_pseudo_labels(ranges, angles, box, torch.tensor([0.9]), K, T, (W, H))
    assert out.centers.shape == (1, 2)
    err = float((out.centers[0] - torch.tensor(person)).norm())
    assert err < 0.1, err
    # the person's leg points are not background, the wall far outside the box is
    xy = torch.stack([ranges * torch.cos(angles), ranges * torch.sin(angles)], 1)
    near_person = (xy - torch.tensor(person)).norm(dim=1) < 0.3
    assert not out.background[near_person].any()
    side = (angles.abs() > math.radians(30)) & (angles.abs() < math.radians(44))  # in view, off the box
    assert out.background[side].all()
    edge = angles.abs() >= math.radians(44.99)       # projects onto u = W: outside the image
    assert edge.sum() == 1 and not out.background[edge].any()


def test_background_only_box_gives_no_label(frame):
    ranges, angles, _ = frame
    box = person_box(4.0, -2.0)[None]      # a person-sized box where only the wall at 8 m is seen
    out = generate_pseudo_labels(ranges, angles, box, torch.tensor([0.95]), K, T, (W, H))
    assert out.centers.shape[0] == 0 and not out.kept_boxes.any()
    # the same box with the height check disabled does produce a (wrong) label on the wall
    cfg = PseudoLabelConfig(person_height_range=None)
    out2 = generate_pseudo_labels(ranges, angles, box, torch.tensor([0.95]), K, T, (W, H), cfg=cfg)
    assert out2.centers.shape[0] == 1 and out2.centers[0, 0] > 7.0


def test_box_filters_apply_thresholds_exactly():
    boxes = torch.tensor([[0, 0, 44, 100], [200, 0, 245, 100], [400, 0, 440, 100], [600, 0, 640, 100],
                          [610, 0, 650, 100]], dtype=torch.float32)
    scores = torch.tensor([0.76, 0.9, 0.75, 0.9, 0.9])
    keep = select_boxes(boxes, scores)
    # box 0: aspect 0.44 < 0.45, score 0.76 > 0.75 -> kept; box 1: aspect 0.45 (not < 0.45) -> out;
    # box 2: score 0.75 (not > 0.75) -> out; boxes 3 and 4 overlap by 30/40 = 0.75 >= 0.4 -> out
    assert keep.tolist() == [True, False, False, False, False]
    r = overlap_ratio(torch.tensor([[0, 0, 10, 10], [6, 0, 16, 10]], dtype=torch.float32))
    assert torch.allclose(r, torch.tensor([0.4, 0.4]))
    assert select_boxes(torch.tensor([[0, 0, 10, 100], [6, 0, 16, 100]], dtype=torch.float32),
                        torch.tensor([0.9, 0.9])).tolist() == [False, False]   # 0.4 is not < 0.4
    cfg = PseudoLabelConfig(max_overlap=0.41)
    assert select_boxes(torch.tensor([[0, 0, 10, 100], [6, 0, 16, 100]], dtype=torch.float32),
                        torch.tensor([0.9, 0.9]), cfg).tolist() == [True, True]


def test_background_widened_boxes():
    uv = torch.tensor([[100.0, 50], [104.0, 50], [111.0, 50], [-5.0, 50], [float("nan"), float("nan")]])
    box = torch.tensor([[50.0, 0, 100, 100]])
    bg = background_mask(uv, box, (W, H), widen=0.1)   # widened to [47.5, 102.5]
    assert bg.tolist() == [False, True, True, False, False]


def test_targets_and_rates():
    pts = torch.tensor([[0.0, 0], [0.1, 0], [0.2, 0], [0.3, 0], [0.35, 0], [0.6, 0], [5, 5], [6, 6]])
    bg = torch.tensor([False] * 6 + [True, True])
    cls, reg_mask, reg = pseudo_label_targets(pts, torch.tensor([[0.0, 0.0]]), bg, min_points=5)
    assert cls.tolist() == [1, 1, 1, 1, 1, -1, 0, 0]
    assert reg_mask.tolist() == [True] * 6 + [False, False]
    assert torch.allclose(reg[1], torch.tensor([-0.1, 0.0]))
    cls6, _, _ = pseudo_label_targets(pts, torch.tensor([[0.0, 0.0]]), bg, min_points=6)
    assert (cls6[:6] == -1).all()       # too few supporting points: the pseudo-label is dropped
    tpr, tnr = label_rates(cls, torch.tensor([1, 1, 0, 1, 1, 1, 0, 1]))
    assert tpr == pytest.approx(4 / 5) and tnr == pytest.approx(1 / 2)
