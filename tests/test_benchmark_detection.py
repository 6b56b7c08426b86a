"""The detection benchmark's CenterPoint stage breakdown and its dense-conv FLOP count."""
import os

import numpy as np
import torch
from _benchmark_args import load

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
detection = load("detection")


def test_dense_flops_counts_conv_and_transposed_conv_multiply_adds():
    net = torch.nn.Sequential(torch.nn.Conv2d(4, 8, 3, padding=1, bias=False),
                              torch.nn.Conv2d(8, 8, 3, stride=2, padding=1, groups=2),
                              torch.nn.ConvTranspose2d(8, 6, 2, stride=2))
    x = torch.randn(2, 4, 10, 12)
    flops = detection.dense_flops([net], lambda: net(x))
    conv1 = 2 * (2 * 10 * 12) * (4 * 8 * 9)
    conv2 = 2 * (2 * 5 * 6) * (4 * 8 * 9)          # groups=2: 4 input channels per output
    deconv = 2 * (2 * 5 * 6) * (8 * 6 * 4)         # every input pixel meets the 2x2 kernel
    assert flops == conv1 + conv2 + deconv
    assert not any(m._forward_hooks for m in net.modules())   # hooks removed


def test_centerpoint_stages_time_every_stage_of_a_small_model():
    from lidar3d.config import Config
    from lidar3d.datasets.collate import collate
    from lidar3d.registry import MODELS, build

    cfg = Config.fromfile(os.path.join(REPO, "configs/centerpoint/centerpoint_voxelnet_sim3d_jrdb_cpu.py"))
    torch.manual_seed(0)
    model = build(cfg.to_dict()["model"], MODELS).eval()
    g = np.random.default_rng(0)
    pts = np.concatenate([g.uniform([-12, -12, -1.9], [12, 12, 1.9], (4000, 3)), g.uniform(0, 1, (4000, 1))], 1)
    batch = collate([dict(points=pts.astype(np.float32))])
    st = detection.centerpoint_stages(model, batch, repeat=1, device=torch.device("cpu"))
    assert set(detection.STAGES) <= set(st)
    assert all(st[k] >= 0 for k in detection.STAGES) and st["sparse encoder"] > 0 and st["BEV backbone + FPN"] > 0
    assert st["dense GFLOP"] > 0 and st["dense s"] == st["BEV backbone + FPN"] + st["head"]
    assert 0 < st["GEMMs alone"] < st["convs"] and st["kernel maps"] > 0
    assert st["convs"] + st["kernel maps"] < 3 * st["sparse encoder"]
