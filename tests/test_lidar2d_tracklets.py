"""Tracklets through SPAAM's attention, their plot, and the detect_2d / export_onnx command lines."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from lidar3d.models.lidar2d.tracklets import TrackletBuilder, plot_tracklets

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _last(n, groups, shift=0, window=5):
    """Beams ``groups[i]`` vote for detection i; attention points ``shift`` beams back."""
    assignment = np.full(n, -1)
    for i, g in enumerate(groups):
        assignment[list(g)] = i
    attention = np.zeros((n, window))
    attention[:, window // 2 - shift] = 1.0       # most similar previous point: n - shift
    return dict(assignment=assignment, attention=attention, window=window)


def test_walking_person_makes_one_tracklet_and_a_jump_starts_another():
    b = TrackletBuilder(max_distance=0.5)
    for t in range(6):   # one person moving 0.1 m and one beam per scan; a static one at beams 40-44
        ids = b.update([[2.0 + 0.1 * t, 0.0], [5.0, 5.0]], [0.9, 0.6],
                       _last(60, [range(10 + t, 15 + t), range(40, 45)], shift=1 if t else 0))
    assert len(set(ids)) == 2
    tracks = b.tracklets(min_length=5)
    assert len(tracks) == 2 and all(len(t["frames"]) == 6 for t in tracks)
    assert tracks[0]["confidence"] == pytest.approx(0.9)
    # The first person jumps 2 m: the same beams, but too far -> a new tracklet.
    ids2 = b.update([[4.5, 0.0], [5.0, 5.0]], [0.9, 0.6], _last(60, [range(16, 21), range(40, 45)], shift=1))
    assert ids2[0] not in ids and ids2[1] == ids[1]
    assert len(b.tracklets(min_length=1)) == 3
    assert len(b.tracklets(min_length=1, min_confidence=0.7)) == 2


def test_without_attention_same_beam_is_used(tmp_path):
    b = TrackletBuilder()
    for t in range(3):
        last = dict(assignment=np.r_[np.zeros(5, int), -np.ones(5, int)], attention=None, window=None)
        ids = b.update([[1.0, 0.05 * t]], [0.8], last)
    assert ids.tolist() == [0]
    plot_tracklets(b.tracklets(), str(tmp_path / "t.png"), points=np.random.rand(50, 2),
                   gt_centers=np.zeros((1, 2)))
    assert (tmp_path / "t.png").stat().st_size > 1000


def test_detect_2d_and_export_cli(tmp_path):
    cfg = tmp_path / "tiny.py"
    cfg.write_text("model = dict(type='DRSPAAM', window=5, channels=((8, 8), (8, 16), (16,)), "
                   "cutout=dict(num_points=16), dropout=0.0)\n")
    scans = (1 + 5 * np.random.default_rng(0).random((3, 450))).astype(np.float32)
    scans[1, ::3] = np.nan
    np.save(tmp_path / "scans.npy", scans)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    out = tmp_path / "dets.jsonl"
    subprocess.run([sys.executable, os.path.join(REPO, "tools", "detect_2d.py"), str(cfg), "none",
                    str(tmp_path / "scans.npy"), "--out", str(out), "--tracklets", str(tmp_path / "tr.png"),
                    "--threads", "1"], check=True, env=env, capture_output=True)
    lines = [json.loads(line) for line in out.read_text().splitlines()]
    assert [r["frame"] for r in lines] == [0, 1, 2] and all(len(r["centers"]) == len(r["scores"]) for r in lines)
    assert (tmp_path / "tr.png").exists()
    bad = subprocess.run([sys.executable, os.path.join(REPO, "tools", "detect_2d.py"), str(cfg), "none",
                          str(tmp_path / "scans.npy"), "--sensor", "jrdb"], env=env, capture_output=True, text=True)
    assert bad.returncode != 0 and "450 beams" in bad.stderr
    pytest.importorskip("onnxruntime")
    res = subprocess.run([sys.executable, os.path.join(REPO, "tools", "export_onnx.py"), str(cfg), "none",
                          "--out", str(tmp_path / "m.onnx")], check=True, env=env, capture_output=True, text=True)
    assert "max |onnxruntime - pytorch|" in res.stdout and (tmp_path / "m.onnx").exists()
