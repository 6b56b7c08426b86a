"""Cutouts (thesis eq. 4.1-4.2): geometry, value range, no-return handling, batched == per-point reference."""
import math

import numpy as np
import pytest
import torch

from lidar3d.models.lidar2d.cutout import (angles_to_index, cutout_sample_angles, is_full_circle, make_cutouts,
                                           sanitize_ranges, subsample_index)

DROW_ANGLES = torch.linspace(-math.radians(112.25), math.radians(112.25), 450)


def reference_cutout(scan, angles, n, width, depth, num_points, mode, max_range, area_samples):
    """Straightforward per-point implementation of the definition (numpy, one cutout)."""
    scan = np.where(np.isfinite(scan) & (scan > 0) & (scan <= max_range), scan, max_range)
    r = scan[n]
    half = math.atan(0.5 * width / r)
    sub = area_samples if mode == "area" else 1
    step = angles[1] - angles[0]
    out = []
    for m in range(num_points):
        vals = []
        for s in range(sub):
            a = angles[n] + half * ((2 * (m * sub + s) + 1) / (num_points * sub) - 1)
            if a < angles[0] - step / 2 or a > angles[-1] + step / 2:
                v = max_range
            else:
                v = scan[int(np.argmin(np.abs(angles - a)))]
            vals.append(min(max(v - r, -depth), depth) / depth)
        out.append(np.mean(vals))
    return np.array(out)


def test_constant_range_arc_gives_a_flat_cutout():
    scan = torch.full((450,), 3.0)
    cut = make_cutouts(scan, DROW_ANGLES)
    assert cut.shape == (450, 56)
    assert torch.all(cut[20:-20] == 0)            # inside the FoV: exactly flat
    assert torch.all(cut[0, :10] == 1.0)           # the window of the first beam runs off the FoV: background


def test_straight_wall_is_nearly_flat_and_symmetric():
    wall = 2.0 / torch.cos(DROW_ANGLES)            # the wall x = 2 m in front of the sensor
    wall = torch.where(DROW_ANGLES.abs() < 1.3, wall, torch.full_like(wall, 29.96))
    cut = make_cutouts(wall, DROW_ANGLES, centre_index=torch.tensor([224]))[0]
    assert cut.abs().max() < 0.1                   # a 1 m wide window at 2 m sees a 6 cm bulge at most
    assert torch.allclose(cut, cut.flip(0), atol=0.02)


@pytest.mark.parametrize("r", [0.8, 2.0, 6.0])
def test_window_half_width_is_arctan_half_width_over_range(r):
    width = 1.0
    half = math.atan(0.5 * width / r)
    fine = torch.linspace(-1.0, 1.0, 4001)         # 0.03 deg beams, so the edge is resolved
    centre = 2000
    inside = (fine - fine[centre]).abs() <= half
    # Beams just inside the window are 0.5 m farther; beyond it, 0.5 m nearer.
    scan = torch.where(inside, torch.full_like(fine, r + 0.5), torch.full_like(fine, r - 0.5))
    scan[centre] = r
    cut = make_cutouts(scan, fine, centre_index=torch.tensor([centre]), width=width, num_points=56, mode="sample")[0]
    assert torch.all(cut[1:-1][cut[1:-1] != 0] > 0)   # nothing from outside the window is read
    samples = cutout_sample_angles(fine[[centre]], torch.tensor([r]), width, 56)[0] - fine[centre]
    assert samples.abs().max() == pytest.approx(half * (1 - 1 / 56), rel=1e-5)
    # Widening the window by 25% reaches the nearer beams at both ends.
    wider = make_cutouts(scan, fine, centre_index=torch.tensor([centre]), width=1.25 * width, mode="sample")[0]
    assert wider[0] < 0 and wider[-1] < 0


def test_values_in_unit_interval_with_bad_ranges():
    g = torch.Generator().manual_seed(0)
    scan = torch.rand(3, 450, generator=g) * 35
    scan[0, ::7] = float("nan")
    scan[1, ::5] = float("inf")
    scan[2, ::3] = 0.0
    for mode in ("area", "sample"):
        cut = make_cutouts(scan, DROW_ANGLES, mode=mode, depth=0.7)
        assert torch.isfinite(cut).all()
        assert cut.min() >= -1 and cut.max() <= 1
    assert torch.all(sanitize_ranges(scan, 29.96)[0, ::7] == 29.96)


@pytest.mark.parametrize("mode,width,depth,points", [("area", 1.0, 1.0, 56), ("sample", 1.66, 2.0, 48)])
def test_batched_equals_per_point_reference(mode, width, depth, points):
    g = torch.Generator().manual_seed(1)
    scans = 1.0 + 8 * torch.rand(2, 3, 450, generator=g)
    scans[0, 1, 100:120] = float("nan")
    cut = make_cutouts(scans, DROW_ANGLES, width=width, depth=depth, num_points=points, mode=mode,
                       area_samples=4)
    assert cut.shape == (2, 3, 450, points)
    angles = DROW_ANGLES.numpy().astype(np.float64)
    for b, t, n in [(0, 0, 0), (0, 1, 110), (1, 2, 225), (1, 0, 449), (0, 2, 37)]:
        ref = reference_cutout(scans[b, t].numpy().astype(np.float64), angles, n, width, depth, points, mode,
                               29.96, 4)
        np.testing.assert_allclose(cut[b, t, n].numpy(), ref, atol=1e-4)


def test_fixed_location_centres_and_subsampling():
    scans = torch.stack([torch.full((450,), 5.0), torch.full((450,), 2.0)])
    idx = subsample_index(450, 3)
    assert idx.shape == (150,) and int(idx[1]) == 3
    cut = make_cutouts(scans, DROW_ANGLES, centre_index=idx, centre_ranges=scans[1, idx])
    assert cut.shape == (2, 150, 56)
    assert torch.all(cut[0, 30:-30] == 1.0)      # the older scan is 3 m behind today's centres: clipped
    assert torch.all(cut[1, 30:-30] == 0.0)


def test_angle_index_and_full_circle():
    full = torch.arange(1091) * (2 * math.pi / 1091) - math.pi
    assert is_full_circle(full) and not is_full_circle(DROW_ANGLES)
    idx = angles_to_index(torch.tensor([full[-1] + 0.6 * (full[1] - full[0]), -3.0]), full, circular=True)
    assert int(idx[0]) == 0
    out = angles_to_index(torch.tensor([DROW_ANGLES[0] - 0.1, 0.0]), DROW_ANGLES)
    assert int(out[0]) == -1 and int(out[1]) in (224, 225)
    with pytest.raises(ValueError, match="450 beams"):
        make_cutouts(torch.ones(10), DROW_ANGLES)
