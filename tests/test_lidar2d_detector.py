"""Streaming Detector: bad ranges, scan lengths, batch equivalence, config + checkpoint; ONNX == PyTorch."""
import math

import numpy as np
import pytest
import torch

from lidar3d.apis import Detector
from lidar3d.models.lidar2d import DROW, DRSPAAM

TINY = dict(channels=((8, 8), (8, 16), (16,)), fuse_after=2, cutout=dict(num_points=16), dropout=0.0)
DROW_GRID = np.linspace(-math.radians(112.25), math.radians(112.25), 450).astype(np.float32)
JRDB_GRID = (np.arange(1091) * 2 * math.pi / 1091 - math.pi).astype(np.float32)


def _model(cls=DRSPAAM, **kw):
    torch.manual_seed(0)
    m = cls(**TINY, **kw).eval()
    for mod in m.modules():  # non-trivial BN statistics, so eval-mode folding is exercised
        if isinstance(mod, torch.nn.BatchNorm1d):
            mod.running_mean.uniform_(-0.1, 0.1)
            mod.running_var.uniform_(0.5, 2.0)
    return m


def _scan(n=450, seed=0):
    return (1.0 + 6 * np.random.default_rng(seed).random(n)).astype(np.float32)


def test_all_max_range_scan_gives_no_detections():
    det = Detector(_model(), scan_angles=DROW_GRID)
    for _ in range(3):
        centers, scores = det(np.full(450, 29.96, dtype=np.float32))
        assert centers.shape == (0, 2) and scores.shape == (0,)


def test_nan_inf_and_zero_are_no_returns():
    scan = _scan()
    bad, clean = scan.copy(), scan.copy()
    bad[::10], bad[5::10], bad[7::10] = np.nan, np.inf, 0.0
    clean[::10] = clean[5::10] = clean[7::10] = 29.96
    a, b = Detector(_model(), scan_angles=DROW_GRID), Detector(_model(), scan_angles=DROW_GRID)
    for _ in range(2):
        ca, sa = a(bad)
        cb, sb = b(clean)
        assert np.isfinite(ca).all() and np.isfinite(sa).all()
        np.testing.assert_allclose(ca, cb, atol=1e-5)
        np.testing.assert_allclose(sa, sb, atol=1e-6)


def test_any_scan_length_and_grid_changes_reset():
    det = Detector(_model(min_spacing_deg=0.5), scan_angles=DROW_GRID)
    det(_scan())
    assert det.state is not None and det.state.shape[1] == 450
    with pytest.raises(ValueError, match="1091 ranges but the angular grid has 450"):
        det(_scan(1091))
    det.set_angles(JRDB_GRID)
    assert det.state is None and det.centre_index.shape[0] == 546   # every 2nd beam of the 0.33° grid
    c, s = det(_scan(1091))
    assert c.shape[1] == 2 and det.state.shape[1] == 546
    det.set_angles(angle_min=-1.0, angle_increment=0.01, num_beams=201)
    assert det(_scan(201))[0].shape[1] == 2
    with pytest.raises(RuntimeError, match="set_angles"):
        Detector(_model())(_scan())


def test_streaming_detector_equals_batch_predict():
    model = _model(num_frames=4)
    det = Detector(model, scan_angles=DROW_GRID)
    scans = np.stack([_scan(seed=s) for s in range(4)])
    for s in scans:
        centers, scores = det(s)
    batch = dict(scans=torch.from_numpy(scans)[None], scan_angles=torch.from_numpy(DROW_GRID)[None])
    ref = model.predict(batch)[0]
    np.testing.assert_allclose(centers, ref["centers"], atol=1e-5)
    np.testing.assert_allclose(scores, ref["scores"], atol=1e-6)
    assert det.last["attention"].shape == (450, 11) and det.last["assignment"].shape == (450,)


def test_from_config_with_checkpoint(tmp_path):
    from lidar3d.config import Config
    cfg_path = tmp_path / "tiny.py"
    cfg_path.write_text("model = dict(type='DROW', num_frames=1, channels=((8, 8), (8, 16), (16,)), "
                        "cutout=dict(num_points=16), dropout=0.0)\n")
    model = _model(DROW)
    torch.save(dict(state_dict=model.state_dict()), tmp_path / "w.pth")
    det = Detector.from_config(str(cfg_path), str(tmp_path / "w.pth"), scan_angles=DROW_GRID)
    ref = Detector(model, scan_angles=DROW_GRID)
    np.testing.assert_allclose(det(_scan())[1], ref(_scan())[1], atol=1e-6)
    assert isinstance(Config.fromfile(str(cfg_path)).model, dict)


@pytest.mark.parametrize("cls,kw,grid", [(DROW, dict(), DROW_GRID), (DROW, dict(num_frames=3), DROW_GRID),
                                         (DRSPAAM, dict(window=5), DROW_GRID),
                                         (DRSPAAM, dict(window=5, stride=1), JRDB_GRID)])
def test_onnx_outputs_equal_pytorch(cls, kw, grid, tmp_path):
    pytest.importorskip("onnxruntime")
    pytest.importorskip("onnx")
    from lidar3d.export.onnx_lidar2d import OnnxStreamer, export_lidar2d_onnx
    model = _model(cls, **kw)
    path = export_lidar2d_onnx(model, str(tmp_path / "net.onnx"), num_centres=64)
    streamer = OnnxStreamer(model, path)
    angles = torch.from_numpy(grid)
    idx = model.centre_index(angles)[None]
    state = None
    with torch.no_grad():
        for seed in range(4):
            scan = torch.from_numpy(_scan(len(grid), seed))[None]
            ref, state = model.step(scan, angles, idx, state)
            out = streamer.step(scan, angles, idx)
            for key in ("cls_logits", "offsets"):
                torch.testing.assert_close(out[key], ref[key], atol=1e-4, rtol=1e-4)
    if cls is DRSPAAM:
        np.testing.assert_allclose(streamer.template, state[0].numpy(), atol=1e-4)
    det = Detector(model, scan_angles=grid, backend="onnxruntime", onnx_path=path)
    assert det(_scan(len(grid)))[0].shape[1] == 2
