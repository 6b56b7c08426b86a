"""DistanceAP's default mode equals the published DROW / DR-SPAAM evaluation (a literal slow reference
with a full assignment per accepted detection); its speed: tests/test_benchmark_metric_speed.py."""
import numpy as np
import pytest

from lidar3d.evaluation.ap_2d import DistanceAP, match_frames, max_matching_gains

import _drow_ap_reference as ref


def _metric(dets, scores, gts, **kw):
    m = DistanceAP(radii=(0.3, 0.5), **kw)
    m.process([dict(centers=d, scores=s) for d, s in zip(dets, scores)], dict(gt_centers=gts))
    return m.evaluate()


@pytest.mark.parametrize("seed", range(6))
def test_equals_the_reference_on_random_crowded_frames(seed):
    dets, scores, gts = ref.random_frames(np.random.default_rng(seed), 60)
    out = _metric(dets, scores, gts)
    for r in (0.3, 0.5):
        expect = ref.evaluate(dets, scores, gts, r)
        assert out[f"AP_{r:g}"] == pytest.approx(expect["ap"], abs=1e-9)
        assert out[f"peak_F1_{r:g}"] == pytest.approx(expect["peak_f1"], abs=1e-9)
        assert out[f"EER_{r:g}"] == pytest.approx(expect["eer"], abs=1e-9)


def test_maximum_matching_differs_from_greedy():
    # d0 reaches both persons and is nearer g0; d1 reaches only g0. Greedy gives d0 its nearest (g0)
    # and leaves d1 with nobody; the maximum matching pairs d0-g1 and d1-g0.
    gts = [np.array([[0.0, 0.0], [0.55, 0.0]])]
    dets = [np.array([[0.1, 0.0], [0.0, 0.4]])]
    scores = [np.array([0.9, 0.8])]
    _, tp_ref, _ = match_frames(dets, scores, gts, 0.5)
    _, tp_env, _ = match_frames(dets, scores, gts, 0.5, mode="envelope")
    assert tp_ref.tolist() == [True, True] and tp_env.tolist() == [True, False]


def test_augmenting_path_through_a_chain():
    # d0 reaches g0,g1; d1 reaches g0 only; d2 reaches g1 only... a path must reroute d0 twice
    within = np.array([[[1, 1, 0], [1, 0, 0], [0, 1, 1], [0, 1, 0]]], dtype=bool)
    assert max_matching_gains(within, np.array([4])).tolist() == [[True, True, True, False]]
    within = np.ones((1, 5, 3), dtype=bool)
    assert max_matching_gains(within, np.array([5])).tolist() == [[True, True, True, False, False]]


def test_radius_is_inclusive_and_float32():
    gts = [np.array([[0.0, 0.0]])]
    on_circle = [np.array([[0.5, 0.0]])]
    out = _metric(on_circle * 2, [np.array([0.9])] * 2, gts * 2)
    assert out["AP_0.5"] == pytest.approx(0.5)                  # two points: (0.5, 1) and (1, 1)
    r32 = float(np.float32(0.3))                                # 0.30000001192...: inside the float32 radius
    inside = [np.array([[(0.3 + r32) / 2, 0.0]])]
    assert _metric(inside * 2, [np.array([0.9])] * 2, gts * 2)["AP_0.3"] == pytest.approx(0.5)


def test_no_area_under_a_single_point_and_nan_without_ground_truth():
    out = _metric([np.array([[0.0, 0.0]])], [np.array([0.9])], [np.array([[0.0, 0.0]])])
    assert out["AP_0.5"] == 0.0 and out["peak_F1_0.5"] == 1.0 and out["EER_0.5"] == 1.0
    out = _metric([np.array([[0.0, 0.0]])], [np.array([0.9])], [np.zeros((0, 2))])
    assert all(np.isnan(v) for v in out.values())


def test_envelope_mode_is_kept_as_an_option_and_differs():
    dets, scores, gts = ref.random_frames(np.random.default_rng(11), 200)
    a = _metric(dets, scores, gts)
    b = _metric(dets, scores, gts, ap_mode="envelope")
    assert abs(b["AP_0.5"] - a["AP_0.5"]) > 1e-3
    with pytest.raises(ValueError, match="ap_mode"):
        DistanceAP(ap_mode="voc")
