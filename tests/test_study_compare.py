"""The 2D-vs-3D study tool produces every table and figure on a small synthetic run (untrained models:
this checks the plumbing, the numbers are not meaningful), plus the study's building blocks."""
import json
import os
import sys

import numpy as np
import pytest
import torch

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tools"))

from lidar3d.study.eer import detected_by_table, detected_mask, eer_threshold  # noqa: E402
from lidar3d.study.lift_boxes import lift_bev, mean_box_height  # noqa: E402

STUDY = """
sim = dict(type='Sim3DLidar', preset='jrdb', classes=['pedestrian'], seq_len=20, label_every=5, num_scans=2)
dataset = dict(sim, split='test', num_samples=3)
box_height = dict(dataset=dict(sim, split='train', num_samples=2), num_frames=2)
laser_detector = dict(model=dict(type='DRSPAAM', num_frames=2, window=5, embed_channels=8, dropout=0.0, stride=2,
                                 channels=((8, 8, 16), (16, 16, 32), (32, 32, 32), (32, 16)), cutout=dict(num_points=16),
                                 box_head=True))
lidar_detector = dict(model=dict(type='CenterPoint', class_names=['pedestrian'],
    backbone=dict(type='VoxelNet', in_channels=4, voxel_size=[0.4, 0.4, 0.5], point_cloud_range=[-25.6, -25.6, -2.0, 25.6, 25.6, 2.0],
                  middle_encoder=dict(type='SparseEncoder', base_channels=4, output_channels=8, encoder_channels=((4,), (8, 8)),
                                      encoder_paddings=((1,), (1, 1))),
                  backbone=dict(type='SECOND', out_channels=(8, 8), layer_nums=(1, 1), layer_strides=(1, 2)),
                  neck=dict(type='SECONDFPN', out_channels=(8, 8), upsample_strides=(1, 2))),
    head=dict(type='CenterHead', tasks=None, with_velocity=False, code_weights=[1.0] * 8, share_channels=8, head_channels=8,
              test_cfg=dict(score_threshold=0.0, nms_type='circle', nms_radius=0.4, post_max_size=50))))
fusion = dict(match_radius=0.5, score_fusion='noisy_or')
study = dict(radii=[0.25, 0.5, 1.0], distance_bins=[0, 4, 8], crowd_bins=[0, 1, 2])
"""


def test_study_tool_writes_every_table_and_figure(tmp_path):
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        import compare_2d_3d
        cfg = tmp_path / "study.py"
        cfg.write_text(STUDY)
        res, paths = compare_2d_3d.main([str(cfg), "--out-dir", str(tmp_path / "out"), "--device", "cpu"])
    finally:
        torch.set_num_threads(old)
    assert set(res["table_6_1"]) == {"DR-SPAAM", "CenterPoint", "Late fusion"}
    for row in res["table_6_1"].values():
        assert set(row) == {f"{k}_{s}" for k in ("box", "bev", "centroid") for s in ("default", "2d_visible")}
    for key, n in (("radius", 3), ("distance", 3), ("crowd", 3)):
        for curves in res[key].values():
            assert all(len(v) == n for v in curves.values())
    assert {"both", "only DR-SPAAM", "only CenterPoint", "none"} <= set(res["table_6_4"]["default"])
    assert abs(sum(res["table_6_4"]["default"][k] for k in ("both", "only DR-SPAAM", "only CenterPoint", "none")) - 1) < 1e-9
    assert set(res["runtime_ms"]) == {"DR-SPAAM", "CenterPoint", "Late fusion"}
    assert res["box_height"]["count"] > 0 and 0.5 < res["box_height"]["dz"] < 2.5
    md = open(paths["report"]).read()
    for needle in ("table 6.1", "table 6.4", "Runtime", "study_radius.png", "study_distance.png", "study_crowd.png"):
        assert needle in md
    for key in ("radius", "distance", "crowd"):
        assert os.path.getsize(paths[key]) > 1000
    json.load(open(paths["results"]))


def test_lift_and_mean_height():
    h = mean_box_height([np.array([[0, 0, 0.1, 0.8, 0.6, 1.6, 0]]), np.array([[1, 1, 0.3, 0.8, 0.6, 1.8, 0]])])
    assert h["cz"] == pytest.approx(0.2) and h["dz"] == pytest.approx(1.7)
    b = lift_bev(np.array([[1.0, 2.0]]), h["cz"], h["dz"], np.array([[1.0, 2.0, 0.4, 0.7, 0.3]]))
    assert np.allclose(b, [[1.0, 2.0, 0.2, 0.7, 0.4, 1.7, 0.3]])
    assert np.allclose(lift_bev(np.array([[1.0, 2.0]]), 0.0, 1.7)[0, 3:5], [0.9, 0.5])
    with pytest.raises(ValueError):
        mean_box_height([])


def test_eer_threshold_and_detected_by():
    gt = [np.array([[0.0, 0.0], [5.0, 0.0]])]
    det_c = [np.array([[0.1, 0.0], [9.0, 9.0], [5.1, 0.0]])]
    det_s = [np.array([0.9, 0.8, 0.3])]
    # at 0.9: P = 1, R = 0.5; at 0.8: P = 0.5, R = 0.5 (equal) -> EER threshold 0.8
    assert eer_threshold(det_c, det_s, gt) == pytest.approx(0.8)
    hit_a = detected_mask(det_c[0], det_s[0], gt[0], 0.8)
    hit_b = detected_mask(det_c[0], det_s[0], gt[0], 0.3)
    assert hit_a.tolist() == [True, False] and hit_b.tolist() == [True, True]
    t = detected_by_table({"A": [hit_a], "B": [hit_b]})
    assert t == {"both": 0.5, "only A": 0.0, "only B": 0.5, "none": 0.0, "num_gt": 2.0}


def test_precise_bn_sets_exact_batch_statistics():
    from lidar3d.engine.precise_bn import precise_bn

    class Net(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.bn = torch.nn.BatchNorm1d(3, momentum=0.01)

        def predict(self, batch):
            return self.bn(torch.as_tensor(batch["x"]).reshape(-1, 3))

    net = Net().eval()
    xs = [dict(x=np.random.default_rng(i).normal(5.0, 2.0, (4, 3)).astype(np.float32)) for i in range(4)]
    assert precise_bn(net, xs, batch_size=2) == 1 and not net.training      # the mode is restored
    mean = np.mean([x["x"] for x in xs], axis=(0, 1))
    assert np.allclose(net.bn.running_mean.numpy(), mean, atol=1e-5)


def test_eer_ignores_detections_of_uncounted_gt():
    gt = [np.array([[0.0, 0.0], [5.0, 0.0]])]
    det_c, det_s = [np.array([[5.0, 0.1], [0.1, 0.0]])], [np.array([0.9, 0.6])]
    # the 0.9 detection matches the uncounted GT: neither TP nor FP, so the curve is just the 0.6 one
    assert eer_threshold(det_c, det_s, gt, gt_counted=[np.array([True, False])]) == pytest.approx(0.6)
    assert eer_threshold(det_c, det_s, gt) == pytest.approx(0.6)     # both counted: P = R = 1 at 0.6
