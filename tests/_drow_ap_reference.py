"""A slow, literal reference of the published DROW / DR-SPAAM evaluation, for tests only.

Detections are accepted one at a time in rank order; after each, the frame's matching is solved from
scratch as a full assignment (scipy's Hungarian solver on the boolean "too far" matrix), exactly as the
reference evaluation does. AP is the trapezoidal area under the raw curve, EER taken after the first
nonzero precision and recall. ``lidar3d.evaluation.ap_2d`` (incremental augmenting paths) is checked
against it.
"""
import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial.distance import cdist


def prec_rec(det_scores, det_coords, det_frames, gt_coords, gt_frames, radius):
    radii = np.full(len(gt_frames), radius, dtype=np.float32)
    frames = np.unique(np.r_[det_frames, gt_frames])
    accepted = {f: [] for f in frames}
    tps = np.zeros(len(frames), dtype=np.int64)
    fps = np.zeros(len(frames), dtype=np.int64)
    fns = np.array([np.sum(gt_frames == f) for f in frames], dtype=np.int64)
    precs = np.full(len(det_scores), np.nan)
    recs = np.full(len(det_scores), np.nan)
    for i, idx in enumerate(reversed(np.argsort(det_scores, kind="mergesort"))):
        frame = det_frames[idx]
        iframe = int(np.flatnonzero(frames == frame)[0])
        accepted[frame].append(idx)
        dets = det_coords[accepted[frame]]
        mask = gt_frames == frame
        gts = gt_coords[mask]
        if len(gts) == 0:
            fps[iframe] += 1
        else:
            too_far = radii[mask][:, None] < cdist(gts, dets)
            igt, idet = linear_sum_assignment(too_far)
            tps[iframe] = np.sum(~too_far[igt, idet])
            fps[iframe] = len(dets) - tps[iframe]
            fns[iframe] = len(gts) - tps[iframe]
        tp, fp, fn = tps.sum(), fps.sum(), fns.sum()
        precs[i] = tp / (fp + tp) if fp + tp > 0 else np.nan
        recs[i] = tp / (fn + tp) if fn + tp > 0 else np.nan
    return recs, precs


def evaluate(frames_det, frames_scores, frames_gt, radius):
    """``dict(ap, peak_f1, eer)`` over frames given as lists of ``[K, 2]``, ``[K]``, ``[M, 2]``."""
    det_coords = np.concatenate([np.reshape(d, (-1, 2)) for d in frames_det])
    det_scores = np.concatenate([np.reshape(s, -1) for s in frames_scores])
    det_frames = np.concatenate([np.full(len(s), f) for f, s in enumerate(frames_scores)])
    gt_coords = np.concatenate([np.reshape(g, (-1, 2)) for g in frames_gt])
    gt_frames = np.concatenate([np.full(len(g), f) for f, g in enumerate(frames_gt)])
    recs, precs = prec_rec(det_scores, det_coords, det_frames, gt_coords, gt_frames, radius)
    assert np.sum(np.diff(recs) >= 0) == len(recs) - 1
    ap = np.trapz(precs, recs)
    peak_f1 = np.max(2 * precs * recs / np.clip(precs + recs, 1e-16, 2 + 1e-16))
    p1, r1 = np.flatnonzero(precs != 0)[0], np.flatnonzero(recs != 0)[0]
    idx = np.argmin(np.abs(precs[p1:] - recs[r1:]))
    return dict(ap=float(ap), peak_f1=float(peak_f1), eer=float((precs[p1 + idx] + recs[r1 + idx]) / 2))


def random_frames(rng, num_frames, max_gt=8):
    """Crowds (persons closer than the radius), duplicates, jittered and far false positives, tied
    scores, and frames without ground truth or without detections."""
    dets, scores, gts = [], [], []
    for f in range(num_frames):
        m = 0 if f % 9 == 4 else int(rng.integers(1, max_gt + 1))
        centre = rng.uniform(-5, 5, 2)
        gt = centre + rng.normal(0, 0.35, (m, 2))            # crowded: many pairs within 0.5 m
        d = []
        for g in gt:
            if rng.random() < 0.8:
                d.append(g + rng.normal(0, 0.2, 2))
            if rng.random() < 0.3:                            # duplicate
                d.append(g + rng.normal(0, 0.25, 2))
        for _ in range(int(rng.integers(0, 3))):             # false positives
            d.append(rng.uniform(-6, 6, 2))
        if f % 11 == 7:
            d = []
        d = np.asarray(d, dtype=np.float64).reshape(-1, 2)
        s = np.round(rng.uniform(0, 1, len(d)), 1 if f % 2 else 3)   # ties within and across frames
        dets.append(d)
        scores.append(s)
        gts.append(gt.reshape(-1, 2))
    return dets, scores, gts
