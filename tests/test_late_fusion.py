"""Late fusion of two BEV person detectors."""
import pytest
import torch

from lidar3d.study.late_fusion import Detections, LateFusion


def test_fusion_matches_and_reweights():
    a = Detections(centers=[[1.0, 0.0], [5.0, 5.0]], scores=[0.8, 0.6])
    b = Detections(centers=[[1.2, 0.0], [9.0, 0.0]], scores=[0.2, 0.9])
    out = LateFusion(match_radius=0.5, score_fusion="noisy_or", unmatched_weight=(0.5, 0.7))(a, b)
    got = {tuple(round(v, 3) for v in c.tolist()): round(float(s), 4) for c, s in zip(out.centers, out.scores)}
    # matched pair: score-weighted centre 0.8*1.0 + 0.2*1.2 = 1.04, noisy-or 1 - 0.2*0.8 = 0.84
    assert got == {(1.04, 0.0): 0.84, (5.0, 5.0): 0.3, (9.0, 0.0): 0.63}


def test_fusion_far_pairs_not_matched_and_boxes_follow_b():
    a = Detections(centers=[[0.0, 0.0]], scores=[0.9], boxes=[[0, 0, 0.5, 0.5, 0.5, 1.7, 0]])
    b = Detections(centers=[[0.3, 0.0], [3.0, 0.0]], scores=[0.9, 0.5],
                   boxes=[[0.3, 0, 0.9, 0.6, 0.6, 1.8, 0.3], [3.0, 0, 0.9, 0.6, 0.6, 1.6, 0]])
    out = LateFusion(match_radius=0.2, nms_radius=0.1)(a, b)
    assert out.centers.shape[0] == 3                  # 0.3 m apart > 0.2 m: not matched
    out = LateFusion(match_radius=0.5, nms_radius=0.1)(a, b)
    assert out.centers.shape[0] == 2
    fused = out.boxes[out.scores.argmax()]
    assert torch.allclose(fused[2:], torch.tensor([0.9, 0.6, 0.6, 1.8, 0.3]))   # size/yaw from B
    assert torch.allclose(fused[:2], torch.tensor([0.15, 0.0]))


def test_fusion_empty_and_bad_mode():
    empty = Detections(centers=torch.zeros(0, 2), scores=torch.zeros(0))
    out = LateFusion()(empty, Detections(centers=[[1.0, 1.0]], scores=[0.5]))
    assert out.centers.shape == (1, 2)
    assert LateFusion()(empty, empty).centers.shape == (0, 2)
    with pytest.raises(ValueError, match="score fusion"):
        LateFusion(score_fusion="product")
