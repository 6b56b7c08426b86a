"""DistanceAP on hand-made cases: the reference definition (default) and the envelope variant."""
import numpy as np
import pytest

from lidar3d.evaluation.ap_2d import DistanceAP, match_frames, pr_curve, summarize
from lidar3d.registry import METRICS, build


def _run(preds, gts, **kw):
    m = build(dict(type="DistanceAP", **kw), METRICS)
    m.process([dict(centers=np.asarray(c, float).reshape(-1, 2), scores=np.asarray(s, float)) for c, s in preds],
              dict(gt_centers=[np.asarray(g, float).reshape(-1, 2) for g in gts]))
    return m.evaluate()


def test_perfect_detections_score_one():
    gts = [[[1, 0], [3, 2]], [[0, 4]]]
    preds = [([[1.05, 0], [3, 2.1]], [0.9, 0.8]), ([[0, 4]], [0.7])]
    out = _run(preds, gts, ap_mode="envelope")
    assert out["AP_0.5"] == pytest.approx(1.0) and out["AP_0.3"] == pytest.approx(1.0)
    # the reference integrates the raw points from recall 1/3 (precision 1) to 1: no area below 1/3
    out = _run(preds, gts)
    assert out["AP_0.5"] == pytest.approx(2 / 3) and out["AP_0.3"] == pytest.approx(2 / 3)
    assert out["peak_F1_0.5"] == pytest.approx(1.0) and out["EER_0.5"] == pytest.approx(1.0)
    assert METRICS.get("DistanceAP").primary == "AP_0.5"


def test_radius_decides_and_duplicates_are_false_positives():
    gts = [[[1, 0]]]
    # 0.4 m off: a hit at 0.5 m, a miss at 0.3 m.
    assert _run([([[1.4, 0]], [0.9])], gts, ap_mode="envelope")["AP_0.3"] == 0.0
    assert _run([([[1.4, 0]], [0.9])], gts, ap_mode="envelope")["AP_0.5"] == pytest.approx(1.0)
    two = [([[1.4, 0]], [0.9]), ([[1.4, 0]], [0.8])]
    assert _run(two, gts * 2)["AP_0.3"] == 0.0
    assert _run(two, gts * 2)["AP_0.5"] == pytest.approx(0.5)
    # Two detections of one person: the more confident matches, the other is a false positive.
    for mode in ("reference", "envelope"):
        scores, tp, num_gt = match_frames([np.array([[1.0, 0.1], [1.0, 0.0]])], [np.array([0.5, 0.9])],
                                          [np.array([[1.0, 0.0]])], 0.5, mode)
        assert num_gt == 1 and sorted(zip(scores, tp)) == [(0.5, False), (0.9, True)]


@pytest.mark.parametrize("mode", ["reference", "envelope"])
def test_one_to_one_in_score_order(mode):
    # Two detections, two GT in reach: both match (greedy: the confident one takes its nearest).
    gts = [np.array([[0.0, 0.0], [0.6, 0.0]])]
    dets = [np.array([[0.35, 0.0], [0.0, 0.0]])]
    scores, tp, _ = match_frames(dets, [np.array([0.9, 0.8])], gts, 0.5, mode)
    assert tp.tolist() == [True, True]
    # Without a second GT nearby, the weaker one finds nothing left.
    scores, tp, _ = match_frames(dets, [np.array([0.9, 0.8])], [gts[0][:1]], 0.5, mode)
    assert tp.tolist() == [True, False]


def test_known_curve_values():
    # Ranked: TP, FP, TP with 3 GT -> precision 1, 1/2, 2/3; recall 1/3, 1/3, 2/3.
    p, r, _ = pr_curve(np.array([0.9, 0.8, 0.7]), np.array([True, False, True]), 3)
    s = summarize(p, r, "envelope")
    assert s["ap"] == pytest.approx(1 / 3 + (2 / 3) * (1 / 3))
    assert s["peak_f1"] == pytest.approx(2 / 3)
    assert s["eer"] == pytest.approx(2 / 3)
    # reference: trapezoids (1/3, 1) -> (1/3, 1/2) -> (2/3, 2/3); EER where |p - r| is smallest
    s = summarize(p, r)
    assert s["ap"] == pytest.approx(0.0 + (1 / 3) * (1 / 2 + 2 / 3) / 2)
    assert s["peak_f1"] == pytest.approx(2 / 3) and s["eer"] == pytest.approx(2 / 3)
    # Leading false positives (precision = recall = 0) are not an equal-error point.
    p, r, _ = pr_curve(np.array([0.9, 0.8, 0.7, 0.6]), np.array([False, True, True, False]), 2)
    assert summarize(p, r, "envelope")["eer"] == pytest.approx(0.5)   # p = r = 1/2 after the first TP
    assert summarize(p, r)["eer"] == pytest.approx(0.5)


def test_empty_frames_and_missing_keys():
    out = _run([(np.zeros((0, 2)), np.zeros(0)), ([[5, 5]], [0.3])], [np.zeros((0, 2)), [[1, 1]]])
    assert out["AP_0.5"] == 0.0
    m = DistanceAP()
    with pytest.raises(KeyError, match="centers"):
        m.process([dict(boxes=np.zeros((0, 7)))], dict(gt_centers=[np.zeros((0, 2))]))
    curves = DistanceAP().curves([dict(centers=np.zeros((1, 2)), scores=np.ones(1), gt=np.zeros((1, 2)))])
    assert set(curves) == {0.3, 0.5} and curves[0.5]["precision"].tolist() == [1.0]
