"""The DistanceAP speed benchmark: its random frames, and the reference mode's 10k-frame time."""
import os
import sys

import numpy as np

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, os.path.join(REPO, "tools"))
from benchmarks import metric_speed  # noqa: E402

sys.path.pop(0)


def test_random_frames_hold_the_asked_detections_and_crowds():
    det, scores, gts = metric_speed.random_frames(200, 20, seed=1)
    assert len(det) == len(scores) == len(gts) == 200
    assert all(d.shape == (20, 2) and s.shape == (20,) for d, s in zip(det, scores))
    assert max(len(g) for g in gts) == 11 and min(len(g) for g in gts) == 0
    # crowds: some persons stand closer to each other than the 0.5 m radius
    close = [np.linalg.norm(g[:, None] - g[None], axis=-1) for g in gts if len(g) > 1]
    assert any(((c < 0.5) & (c > 0)).any() for c in close)


def test_reference_mode_is_fast_on_10k_frames():
    det, scores, gts = metric_speed.random_frames(10000, 20)
    seconds, out = metric_speed.time_mode("reference", det, scores, gts, repeat=1)
    assert 0.0 < out["AP_0.5"] < 1.0
    # target 5 s; the bound leaves room for a loaded CI machine
    assert seconds < 15.0, f"10k frames x 20 detections took {seconds:.1f} s (target: under 5 s)"
