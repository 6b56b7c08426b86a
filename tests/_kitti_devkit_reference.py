"""A slow, literal reference of the KITTI devkit's evaluation (``evaluate_object.cpp``), for tests only.

Every frame, GT and detection is visited in plain Python loops in the devkit's order, with its
comparisons (``<=`` / ``<`` / ``>``) spelled out, so that ``lidar3d.evaluation.kitti_ap`` (vectorised)
can be checked against it on random and edge-case fixtures. Overlaps: image IoU computed here, BEV
IoU from shapely polygons, so neither shares code with the module under test.
"""
import math

import numpy as np

MIN_HEIGHT = (40, 25, 25)
MAX_OCCLUSION = (0, 1, 2)
MAX_TRUNCATION = (0.15, 0.3, 0.5)
MIN_OVERLAP = {"car": 0.7, "pedestrian": 0.5, "cyclist": 0.5}
N_SAMPLE_PTS = 41
NO_DETECTION = -10000000.0


def image_overlap(a, b, criterion=-1):
    """Devkit ``imageBoxOverlap``: IoU (-1) or intersection over the area of ``a`` (0)."""
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    if w <= 0 or h <= 0:
        return 0.0
    inter = w * h
    area_a = (a[2] - a[0]) * (a[3] - a[1])
    area_b = (b[2] - b[0]) * (b[3] - b[1])
    return inter / (area_a + area_b - inter) if criterion == -1 else inter / area_a


def bev_overlap(a, b):
    """BEV IoU of two LiDAR boxes (x, y, z, dx, dy, dz, yaw) with shapely."""
    from shapely.geometry import Polygon

    def poly(box):
        x, y, _, dx, dy, _, yaw = box[:7]
        c, s = math.cos(yaw), math.sin(yaw)
        pts = [(x + c * u - s * v, y + s * u + c * v) for u, v in
               ((dx / 2, dy / 2), (-dx / 2, dy / 2), (-dx / 2, -dy / 2), (dx / 2, -dy / 2))]
        return Polygon(pts)

    pa, pb = poly(a), poly(b)
    inter = pa.intersection(pb).area
    return inter / (pa.area + pb.area - inter)


def clean(gt, dt, cls, diff):
    cls = cls.lower()
    ignored_gt, dc, n_gt = [], [], 0
    for i in range(len(gt["name"])):
        name = str(gt["name"][i]).lower()
        height = gt["bbox"][i][3] - gt["bbox"][i][1]
        if name == cls:
            valid = 1
        elif cls == "pedestrian" and name == "person_sitting":
            valid = 0
        elif cls == "car" and name == "van":
            valid = 0
        else:
            valid = -1
        ignore = (gt["occluded"][i] > MAX_OCCLUSION[diff] or gt["truncated"][i] > MAX_TRUNCATION[diff]
                  or height <= MIN_HEIGHT[diff])
        if valid == 1 and not ignore:
            ignored_gt.append(0)
            n_gt += 1
        elif valid == 0 or (ignore and valid == 1):
            ignored_gt.append(1)
        else:
            ignored_gt.append(-1)
    for i in range(len(gt["name"])):
        if str(gt["name"][i]).lower() == "dontcare":
            dc.append(gt["bbox"][i])
    ignored_dt = []
    for j in range(len(dt["name"])):
        valid = 1 if str(dt["name"][j]).lower() == cls else -1
        height = int(abs(dt["bbox"][j][1] - dt["bbox"][j][3]))      # int32_t in the devkit
        if height < MIN_HEIGHT[diff]:
            ignored_dt.append(1)
        elif valid == 1:
            ignored_dt.append(0)
        else:
            ignored_dt.append(-1)
    return ignored_gt, ignored_dt, dc, n_gt


def statistics(gt, dt, dc, ignored_gt, ignored_dt, overlap, min_overlap, compute_fp, metric, thresh=0.0):
    """Devkit ``computeStatistics`` for one frame: ``(tp, fp, fn, tp_scores)``."""
    nd = len(dt["name"])
    assigned = [False] * nd
    below = [compute_fp and dt["score"][j] < thresh for j in range(nd)]
    tp = fp = fn = 0
    scores = []
    for i in range(len(gt["name"])):
        if ignored_gt[i] == -1:
            continue
        det_idx, valid, max_iou, assigned_ignored = -1, NO_DETECTION, 0.0, False
        for j in range(nd):
            if ignored_dt[j] == -1 or assigned[j] or below[j]:
                continue
            o = overlap(i, j)
            if not compute_fp and o > min_overlap and dt["score"][j] > valid:
                det_idx, valid = j, dt["score"][j]
            elif compute_fp and o > min_overlap and (o > max_iou or assigned_ignored) and ignored_dt[j] == 0:
                max_iou, det_idx, valid, assigned_ignored = o, j, 1.0, False
            elif compute_fp and o > min_overlap and valid == NO_DETECTION and ignored_dt[j] == 1:
                det_idx, valid, assigned_ignored = j, 1.0, True
        if valid == NO_DETECTION and ignored_gt[i] == 0:
            fn += 1
        elif valid != NO_DETECTION and (ignored_gt[i] == 1 or ignored_dt[det_idx] == 1):
            assigned[det_idx] = True
        elif valid != NO_DETECTION:
            tp += 1
            scores.append(dt["score"][det_idx])
            assigned[det_idx] = True
    if compute_fp:
        for j in range(nd):
            if not (assigned[j] or ignored_dt[j] == -1 or ignored_dt[j] == 1 or below[j]):
                fp += 1
        nstuff = 0
        if metric == "2d":
            for box in dc:
                for j in range(nd):
                    if assigned[j] or ignored_dt[j] in (-1, 1) or below[j]:
                        continue
                    if image_overlap(dt["bbox"][j], box, 0) > min_overlap:
                        assigned[j] = True
                        nstuff += 1
        fp -= nstuff
    return tp, fp, fn, scores


def thresholds(scores, n_gt):
    v = sorted(scores, reverse=True)
    t, current = [], 0.0
    for i in range(len(v)):
        l_recall = (i + 1) / n_gt
        r_recall = (i + 2) / n_gt if i < len(v) - 1 else l_recall
        if (r_recall - current) < (current - l_recall) and i < len(v) - 1:
            continue
        t.append(v[i])
        current += 1.0 / (N_SAMPLE_PTS - 1.0)
    return t


def evaluate(gt_annos, dt_annos, cls, diff, metric):
    """``(AP_R40, AP_R11)`` in percent, or ``(nan, nan)`` with no counting GT."""
    min_overlap = MIN_OVERLAP[cls.lower()]
    cleaned = [clean(g, d, cls, diff) for g, d in zip(gt_annos, dt_annos)]
    n_gt = sum(c[3] for c in cleaned)
    if n_gt == 0:
        return float("nan"), float("nan")

    def overlap_fn(g, d):
        if metric == "2d":
            return lambda i, j: image_overlap(d["bbox"][j], g["bbox"][i])
        return lambda i, j: bev_overlap(d["boxes_lidar"][j], g["boxes_lidar"][i])

    fns = [overlap_fn(g, d) for g, d in zip(gt_annos, dt_annos)]
    v = []
    for (ig, idt, dc, _), g, d, ov in zip(cleaned, gt_annos, dt_annos, fns):
        v += statistics(g, d, dc, ig, idt, ov, min_overlap, False, metric)[3]
    t = thresholds(v, n_gt)
    precision = [0.0] * N_SAMPLE_PTS
    for k, th in enumerate(t):
        tp = fp = 0
        for (ig, idt, dc, _), g, d, ov in zip(cleaned, gt_annos, dt_annos, fns):
            a, b, _, _ = statistics(g, d, dc, ig, idt, ov, min_overlap, True, metric, th)
            tp, fp = tp + a, fp + b
        precision[k] = tp / (tp + fp)
    for k in range(len(t)):
        precision[k] = max(precision[k:])
    return sum(precision[1:]) / 40 * 100, sum(precision[::4]) / 11 * 100


def random_annos(rng, num_frames, classes=("Car", "Pedestrian", "Cyclist")):
    """GT and detection annos with the values that make the rules matter: heights of exactly 25 / 40 px,
    occlusion and truncation at the thresholds, Van / Person_sitting / DontCare rows, quantised (tied)
    scores, duplicates, false positives, and frames with no GT or no detections."""
    gts, dts = [], []
    names_pool = list(classes) + ["Van", "Person_sitting", "DontCare", "Truck"]
    for f in range(num_frames):
        m = 0 if f % 7 == 0 else int(rng.integers(1, 7))
        names, bbox, boxes, occ, trunc = [], [], [], [], []
        for i in range(m):
            name = names_pool[int(rng.integers(len(names_pool)))]
            x0, y0 = rng.uniform(0, 1000), rng.uniform(0, 200)
            height = float(rng.choice([25.0, 40.0, 24.0, 26.0, 39.5, 41.0, 60.0, 80.0, 20.0]))
            width = rng.uniform(20, 120)
            bbox.append([x0, y0, x0 + width, y0 + height])
            size = {"Car": (3.9, 1.6, 1.5), "Van": (5.0, 2.0, 2.2), "Truck": (8.0, 2.5, 3.0)}.get(
                name, (0.8, 0.6, 1.7) if name != "Cyclist" else (1.8, 0.6, 1.7))
            boxes.append([rng.uniform(0, 60), rng.uniform(-20, 20), -1.0, *size, rng.uniform(-np.pi, np.pi)])
            names.append(name)
            occ.append(int(rng.choice([0, 0, 1, 2, 3])))
            trunc.append(float(rng.choice([0.0, 0.15, 0.3, 0.5, 0.2, 0.6])))
        gt = dict(name=np.asarray(names, dtype="<U16"), bbox=np.asarray(bbox, dtype=np.float64).reshape(-1, 4),
                  boxes_lidar=np.asarray(boxes, dtype=np.float64).reshape(-1, 7),
                  occluded=np.asarray(occ, dtype=np.int64), truncated=np.asarray(trunc, dtype=np.float64))
        d_names, d_bbox, d_boxes, d_scores = [], [], [], []
        for i in range(m):
            if names[i] == "DontCare" or rng.random() < 0.25:
                continue
            for _ in range(1 if rng.random() < 0.8 else 2):        # some duplicates
                jitter = rng.normal(0, [0.3, 0.3, 0.0, 0.1, 0.1, 0.0, 0.1])
                d_boxes.append(np.asarray(boxes[i]) + jitter)
                b = np.asarray(bbox[i]) + rng.normal(0, 2.0, 4) * (rng.random() < 0.5)
                d_bbox.append(b)
                label = names[i] if names[i] in classes else str(rng.choice(classes))
                d_names.append(label)
                d_scores.append(round(float(rng.uniform(0, 1)), 1))      # ties
        for _ in range(int(rng.integers(0, 3))):                          # false positives
            x0, y0 = rng.uniform(0, 1000), rng.uniform(0, 200)
            d_bbox.append([x0, y0, x0 + 50, y0 + float(rng.choice([25.0, 30.0, 50.0]))])
            d_boxes.append([rng.uniform(0, 60), rng.uniform(-20, 20), -1.0, 3.9, 1.6, 1.5, 0.0])
            d_names.append(str(rng.choice(classes)))
            d_scores.append(round(float(rng.uniform(0, 1)), 1))
        dts.append(dict(name=np.asarray(d_names, dtype="<U16"), bbox=np.asarray(d_bbox, dtype=np.float64).reshape(-1, 4),
                        boxes_lidar=np.asarray(d_boxes, dtype=np.float64).reshape(-1, 7),
                        score=np.asarray(d_scores, dtype=np.float64)))
        gts.append(gt)
    return gts, dts
