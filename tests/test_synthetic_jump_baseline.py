"""Jump-distance baseline: finds an isolated leg pair, rejects walls, works through the model contract."""
import numpy as np

from lidar3d.datasets.collate import collate
from lidar3d.datasets.synthetic import Sim2DLaser
from lidar3d.models.lidar2d import JumpDistanceDetector
from lidar3d.datasets.synthetic.laser2d_presets import beam_angles
from lidar3d.datasets.synthetic.raycast2d import cast_rays_2d
from lidar3d.registry import MODELS, build


def _scan(circles, segments):
    angles = beam_angles(450, 224.5).astype(np.float64)
    r, _ = cast_rays_2d(np.zeros(2), angles, circles, segments)
    return np.where(np.isfinite(r), r, 29.96).astype(np.float32), angles.astype(np.float32)


def test_leg_pair_in_front_of_wall_is_one_person():
    legs = np.array([[3.0, 0.5, 0.06], [3.0, 0.75, 0.06]])
    wall = np.array([[6.0, -20.0, 6.0, 20.0]])
    scan, angles = _scan(legs, wall)
    det = JumpDistanceDetector()
    centers, scores = det.detect(scan, angles, 29.96)
    assert len(centers) >= 1
    best = centers[np.argmax(scores)]
    assert np.linalg.norm(best - np.array([3.0, 0.625])) < 0.1
    # The wall alone produces no person.
    scan, angles = _scan(np.zeros((0, 3)), wall)
    assert len(det.detect(scan, angles, 29.96)[0]) == 0


def test_predict_follows_the_model_contract():
    ds = Sim2DLaser(num_samples=4, seq_len=4, num_scans=2)
    model = build(dict(type="JumpDistanceDetector"), MODELS)
    out = model.predict(collate([ds[0], ds[1]]))
    assert len(out) == 2
    for o in out:
        assert o["centers"].shape[1] == 2 and o["centers"].shape[0] == o["scores"].shape[0]
        assert np.all(np.diff(o["scores"]) <= 0)
