"""KITTI AP against the devkit's rules, one edge case each, and against a literal slow reference
(``tests/_kitti_devkit_reference.py``) on random fixtures full of boundary values."""
import math

import numpy as np
import pytest

from lidar3d.evaluation.kitti_ap import kitti_eval

import _kitti_devkit_reference as ref

SIZES = {"Car": (3.9, 1.6, 1.5), "Van": (5.0, 2.0, 2.2), "Pedestrian": (0.8, 0.6, 1.7),
         "Person_sitting": (0.8, 0.6, 1.2), "Cyclist": (1.8, 0.6, 1.7), "DontCare": (1.0, 1.0, 1.0)}


def _gt(objs):
    """objs: (name, height_px, occluded, truncated, x_metres[, bbox])."""
    names, bbox, boxes, occ, trunc = [], [], [], [], []
    for k, o in enumerate(objs):
        name, h, oc, tr, x = o[:5]
        names.append(name)
        bbox.append(o[5] if len(o) > 5 else [100.0 * k, 100.0, 100.0 * k + 50.0, 100.0 + h])
        boxes.append([x, 0.0, -1.0, *SIZES[name], 0.0])
        occ.append(oc)
        trunc.append(tr)
    return dict(name=np.asarray(names, dtype="<U16"), bbox=np.asarray(bbox, dtype=np.float64).reshape(-1, 4),
                boxes_lidar=np.asarray(boxes, dtype=np.float64).reshape(-1, 7),
                occluded=np.asarray(occ, dtype=np.int64), truncated=np.asarray(trunc, dtype=np.float64))


def _dt(objs):
    """objs: (name, score, lidar box [7], bbox [4])."""
    return dict(name=np.asarray([o[0] for o in objs], dtype="<U16"),
                score=np.asarray([o[1] for o in objs], dtype=np.float64),
                boxes_lidar=np.asarray([o[2] for o in objs], dtype=np.float64).reshape(-1, 7),
                bbox=np.asarray([o[3] for o in objs], dtype=np.float64).reshape(-1, 4))


def _copy_of(gt, i, name=None, score=0.9):
    return (name or str(gt["name"][i]), score, gt["boxes_lidar"][i], gt["bbox"][i])


def _ap(gts, dts, cls="Car", metric="bev", diff="easy", repeat=1):
    """(R40, R11); ``repeat`` copies the frames (41 copies: a perfect result reads 100, not 1/11)."""
    out = kitti_eval(list(gts) * repeat, list(dts) * repeat, classes=(cls,), metrics=(metric,))
    return out[f"{cls}_{metric}_{diff}_R40"], out[f"{cls}_{metric}_{diff}_R11"]


def test_undetected_gt_at_exactly_the_minimum_height_is_ignored():
    # 50 frames: an undetected 40.00 px Car and a detected 60 px Car, both unoccluded and untruncated.
    # The devkit ignores the 40 px one at easy (height <= 40), so easy AP is 100 at R40 and R11.
    gts, dts = [], []
    for f in range(50):
        g = _gt([("Car", 40.0, 0, 0.0, 10.0), ("Car", 60.0, 0, 0.0, 20.0)])
        gts.append(g)
        dts.append(_dt([_copy_of(g, 1, score=0.5 + 0.001 * f)]))
    for metric in ("2d", "bev", "3d"):
        assert _ap(gts, dts, metric=metric) == (pytest.approx(100.0), pytest.approx(100.0))
        r40, r11 = _ap(gts, dts, metric=metric, diff="moderate")    # both count at moderate: recall 1/2
        assert r40 == pytest.approx(ref.evaluate(gts, dts, "Car", 1, "2d" if metric == "2d" else "bev")[0])
        assert r40 < 60.0


@pytest.mark.parametrize("height,easy_counts,moderate_counts", [
    (40.0, False, True), (40.01, True, True), (25.0, False, False), (25.01, False, True)])
def test_gt_height_threshold_is_strict(height, easy_counts, moderate_counts):
    g = _gt([("Car", height, 0, 0.0, 10.0)])
    d = _dt([_copy_of(g, 0)])
    out = kitti_eval([g], [d], classes=("Car",), metrics=("bev",))
    for diff, counts in (("easy", easy_counts), ("moderate", moderate_counts)):
        v = out[f"Car_bev_{diff}_R11"]
        assert (v == pytest.approx(100.0 / 11)) if counts else math.isnan(v), (height, diff, v)


@pytest.mark.parametrize("occluded,truncated,counts", [
    (0, 0.15, (True, True, True)), (0, 0.16, (False, True, True)), (1, 0.0, (False, True, True)),
    (1, 0.30, (False, True, True)), (1, 0.31, (False, False, True)), (2, 0.50, (False, False, True)),
    (2, 0.51, (False, False, False)), (3, 0.0, (False, False, False))])
def test_occlusion_and_truncation_thresholds_are_inclusive(occluded, truncated, counts):
    g = _gt([("Car", 60.0, occluded, truncated, 10.0)])
    out = kitti_eval([g], [_dt([_copy_of(g, 0)])], classes=("Car",), metrics=("bev",))
    for diff, c in zip(("easy", "moderate", "hard"), counts):
        v = out[f"Car_bev_{diff}_R11"]
        assert (v == pytest.approx(100.0 / 11)) if c else math.isnan(v), (occluded, truncated, diff, v)


@pytest.mark.parametrize("det_height,counted", [(25.0, True), (24.99, False), (25.99, True)])
def test_detection_height_is_truncated_to_whole_pixels(det_height, counted):
    # moderate: a detection under 25 px (after int truncation) is ignored, so its GT is a miss
    g = _gt([("Car", 60.0, 0, 0.0, 10.0)])
    box = g["bbox"][0].copy()
    box[3] = box[1] + det_height
    d = _dt([("Car", 0.9, g["boxes_lidar"][0], box)])
    r40, _ = _ap([g], [d], metric="bev", diff="moderate", repeat=41)
    assert r40 == (pytest.approx(100.0) if counted else 0.0)


def test_low_detection_of_another_class_is_ignored_not_dropped():
    # the devkit flags a too-low detection as ignored (1) before looking at its class: a low Pedestrian
    # detection on a Car GT then counts as an ignored match for the Car class
    g = _gt([("Car", 60.0, 0, 0.0, 10.0), ("Car", 60.0, 0, 0.0, 20.0)])
    low = g["bbox"][0].copy()
    low[3] = low[1] + 20.0
    d = _dt([("Pedestrian", 0.95, g["boxes_lidar"][0], low), _copy_of(g, 1, score=0.5)])
    assert _ap([g], [d], metric="bev") == pytest.approx(ref.evaluate([g], [d], "Car", 0, "bev"))


@pytest.mark.parametrize("cls,neighbour", [("Car", "Van"), ("Pedestrian", "Person_sitting")])
def test_neighbour_class_is_ignored_at_every_difficulty(cls, neighbour):
    # a detection on the neighbour is neither TP nor FP, even above the top real detection
    g = _gt([(cls, 60.0, 0, 0.0, 10.0), (neighbour, 60.0, 0, 0.0, 20.0)])
    d = _dt([_copy_of(g, 1, name=cls, score=0.99), _copy_of(g, 0, score=0.5)])
    for diff in ("easy", "moderate", "hard"):
        assert _ap([g], [d], cls=cls, diff=diff, repeat=41) == (pytest.approx(100.0), pytest.approx(100.0))


def test_non_neighbour_class_is_a_false_positive():
    # a Car detection on a Cyclist (no neighbour of Car) is an FP above the true positive
    g = _gt([("Car", 60.0, 0, 0.0, 10.0), ("Cyclist", 60.0, 0, 0.0, 20.0)])
    d = _dt([_copy_of(g, 1, name="Car", score=0.99), _copy_of(g, 0, score=0.5)])
    r40, r11 = _ap([g], [d])
    assert (r40, r11) == pytest.approx(ref.evaluate([g], [d], "Car", 0, "bev"))
    assert r11 < 100.0


def test_dontcare_removes_false_positives_in_the_image_metric_only():
    dc_box = [500.0, 100.0, 600.0, 200.0]
    g = _gt([("Car", 60.0, 0, 0.0, 10.0), ("DontCare", 100.0, -1, -1.0, 40.0, dc_box)])
    fp_in_dc = ("Car", 0.99, [40.0, 5.0, -1.0, 3.9, 1.6, 1.5, 0.0], [510.0, 110.0, 590.0, 190.0])
    d = _dt([fp_in_dc, _copy_of(g, 0, score=0.5)])
    assert _ap([g], [d], metric="2d", repeat=41) == (pytest.approx(100.0), pytest.approx(100.0))
    bev = _ap([g], [d], metric="bev", repeat=41)
    assert bev[1] < 100.0 and bev == pytest.approx(ref.evaluate([g] * 41, [d] * 41, "Car", 0, "bev"))
    # a detection covering less than the class threshold of its own area stays an FP
    half_out = ("Car", 0.99, fp_in_dc[2], [550.0, 110.0, 700.0, 190.0])
    assert _ap([g], [_dt([half_out, _copy_of(g, 0, score=0.5)])], metric="2d", repeat=41)[1] < 100.0


@pytest.mark.parametrize("cls,min_overlap", [("Car", 0.7), ("Pedestrian", 0.5), ("Cyclist", 0.5)])
@pytest.mark.parametrize("metric", ["2d", "bev", "3d"])
def test_minimum_overlap_per_class_must_be_exceeded(cls, min_overlap, metric):
    g = _gt([(cls, 60.0, 0, 0.0, 10.0)])
    l, w, h = SIZES[cls]
    # exactly at the threshold is only exact in image pixels (35 / 50 = 0.7); BEV/3D test either side
    fracs = ((min_overlap, False),) if metric == "2d" else ((min_overlap - 0.01, False),)
    for frac, matched in fracs + ((min_overlap + 0.01, True),):
        box = np.array([10.0, 0.0, -1.0, l, w, h, 0.0])
        bbox = g["bbox"][0].copy()
        if metric == "2d":
            bbox[2] = bbox[0] + frac * (bbox[2] - bbox[0])          # nested: IoU = frac
        else:
            box[3] = frac * l                                        # nested in x, same y/z: IoU = frac
            box[0] = 10.0 - (l - box[3]) / 2
        ap = _ap([g], [_dt([(cls, 0.9, box, bbox)])], cls=cls, metric=metric, repeat=41)[1]
        assert ap == (pytest.approx(100.0) if matched else 0.0), (frac, metric)


def test_recall_positions_r40_skips_zero_and_r11_takes_every_fourth():
    # one of two GT found at the top score: one threshold (recall 1/2) fills position 0 only, so
    # R40 (positions 1..40) is 0 and R11 (positions 0, 4, .., 40) is 1/11
    g = _gt([("Car", 60.0, 0, 0.0, 10.0), ("Car", 60.0, 0, 0.0, 20.0)])
    r40, r11 = _ap([g], [_dt([_copy_of(g, 0)])])
    assert r40 == 0.0 and r11 == pytest.approx(100.0 / 11)
    # 40 of 40 found: 40 thresholds fill positions 0..39, position 40 stays 0 -> R40 39/40, R11 10/11
    g = _gt([("Car", 60.0, 0, 0.0, 10.0 * k) for k in range(40)])
    d = _dt([_copy_of(g, k, score=1.0 - 0.01 * k) for k in range(40)])
    assert _ap([g], [d]) == (pytest.approx(97.5), pytest.approx(1000.0 / 11))
    # 41 of 41 found: 41 thresholds, every position is 1
    g = _gt([("Car", 60.0, 0, 0.0, 10.0 * k) for k in range(41)])
    d = _dt([_copy_of(g, k, score=1.0 - 0.01 * k) for k in range(41)])
    assert _ap([g], [d]) == (pytest.approx(100.0), pytest.approx(100.0))


def test_tied_scores_use_the_threshold_inclusively():
    # a TP and an FP with the same score: both are above the threshold taken at that score
    g = _gt([("Car", 60.0, 0, 0.0, 10.0)])
    fp = ("Car", 0.5, [30.0, 5.0, -1.0, 3.9, 1.6, 1.5, 0.0], [300.0, 100.0, 350.0, 160.0])
    d = _dt([fp, _copy_of(g, 0, score=0.5)])
    # one threshold (0.5) at position 0 with precision 1/2: R40 0, R11 50 / 11
    r40, r11 = _ap([g], [d])
    assert r40 == 0.0 and r11 == pytest.approx(50.0 / 11)
    assert (r40, r11) == pytest.approx(ref.evaluate([g], [d], "Car", 0, "bev"))


def test_frames_without_gt_add_false_positives_and_class_without_gt_is_nan():
    g = _gt([("Car", 60.0, 0, 0.0, 10.0)])
    empty = _gt([])
    fp = ("Car", 0.9, [30.0, 5.0, -1.0, 3.9, 1.6, 1.5, 0.0], [300.0, 100.0, 350.0, 160.0])
    gts, dts = [g, empty, empty], [_dt([_copy_of(g, 0, score=0.5)]), _dt([fp]), _dt([])]
    assert _ap(gts, dts) == pytest.approx(ref.evaluate(gts, dts, "Car", 0, "bev"))
    assert _ap(gts, dts)[1] < 100.0
    out = kitti_eval(gts, dts, classes=("Cyclist",), metrics=("bev",))
    assert all(math.isnan(v) for v in out.values())


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("metric", ["2d", "bev"])
def test_equals_the_devkit_reference_on_random_fixtures(seed, metric):
    pytest.importorskip("shapely")
    gts, dts = ref.random_annos(np.random.default_rng(seed), 40)
    ours = kitti_eval(gts, dts, classes=("Car", "Pedestrian", "Cyclist"), metrics=(metric,))
    checked = 0
    for cls in ("Car", "Pedestrian", "Cyclist"):
        for diff, dname in enumerate(("easy", "moderate", "hard")):
            r40, r11 = ref.evaluate(gts, dts, cls, diff, metric)
            a40, a11 = ours[f"{cls}_{metric}_{dname}_R40"], ours[f"{cls}_{metric}_{dname}_R11"]
            if math.isnan(r40):
                assert math.isnan(a40) and math.isnan(a11)
                continue
            assert abs(a40 - r40) < 0.01 and abs(a11 - r11) < 0.01, (cls, dname, a40, r40, a11, r11)
            checked += 1
    assert checked >= 6
