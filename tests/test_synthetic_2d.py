"""Sim2DLaser: determinism, disjoint splits, exact ray casting, labels, temporal coherence."""
import numpy as np
import pytest

from lidar3d.datasets.collate import collate
from lidar3d.datasets.synthetic import Sim2DLaser
from lidar3d.datasets.synthetic.raycast2d import cast_rays_2d, rectangle_segments
from lidar3d.datasets.synthetic.scan_noise import apply_scan_noise
from lidar3d.datasets.synthetic.seeding import SPLITS, scene_seed
from lidar3d.registry import DATASETS, build


def test_wall_at_known_distance_returns_its_range():
    # A wall x = 3 from y=-10..10: the beam at angle a travels 3 / cos(a).
    angles = np.deg2rad(np.linspace(-60, 60, 121))
    ranges, hit = cast_rays_2d(np.zeros(2), angles, segments=np.array([[3.0, -10.0, 3.0, 10.0]]))
    np.testing.assert_allclose(ranges, 3.0 / np.cos(angles), rtol=1e-12)
    assert (hit == 0).all()
    # Facing away from the wall: nothing is hit.
    ranges, hit = cast_rays_2d(np.zeros(2), angles + np.pi, segments=np.array([[3.0, -10.0, 3.0, 10.0]]))
    assert np.isinf(ranges).all() and (hit == -1).all()


def test_leg_circle_points_lie_on_the_circle_facing_the_sensor():
    leg = np.array([[4.0, 1.0, 0.06]])
    angles = np.linspace(-np.pi, np.pi, 20001)
    origin = np.array([0.5, -0.2])
    ranges, hit = cast_rays_2d(origin, angles, circles=leg)
    h = hit == 0
    assert 50 < h.sum() < 200  # subtends about 2 * asin(0.06 / 3.54) = 1.9 deg of 360
    pts = origin + ranges[h, None] * np.stack([np.cos(angles[h]), np.sin(angles[h])], -1)
    np.testing.assert_allclose(np.linalg.norm(pts - leg[0, :2], axis=1), 0.06, atol=1e-9)
    # Only the near half of the circle is seen.
    assert (np.linalg.norm(pts - origin, axis=1) <= np.linalg.norm(leg[0, :2] - origin) + 1e-9).all()


def test_nearest_surface_occludes_the_farther_one():
    circles = np.array([[2.0, 0.0, 0.1], [4.0, 0.0, 0.1]])
    ranges, hit = cast_rays_2d(np.zeros(2), np.array([0.0]), circles=circles,
                               segments=rectangle_segments([6.0, 0.0], [1.0, 1.0], 0.0))
    assert hit[0] == 0 and ranges[0] == pytest.approx(1.9)


def test_noise_writes_no_return_value_and_stays_finite():
    r = np.array([1.0, np.inf, 50.0, 2.0] * 100)
    out = apply_scan_noise(r, np.random.default_rng(0), max_range=29.96, no_return_value=29.96)
    assert np.isfinite(out).all() and out.dtype == np.float32
    assert np.all(out[1::4] == np.float32(29.96)) and np.all(out[2::4] == np.float32(29.96))
    out = apply_scan_noise(r, np.random.default_rng(0), max_range=29.96, no_return_value=0.0, dropout_prob=0)
    assert np.all(out[1::4] == 0.0)


@pytest.mark.parametrize("preset,beams", [("drow", 450), ("jrdb", 1091)])
def test_sample_contract(preset, beams):
    ds = build(dict(type="Sim2DLaser", preset=preset, num_samples=20, num_scans=3, seq_len=10), DATASETS)
    s = ds[7]
    assert s["scans"].shape == (3, beams) and s["scans"].dtype == np.float32
    assert s["scan_angles"].shape == (beams,) and s["scan_angles"].dtype == np.float32
    assert s["gt_centers"].ndim == 2 and s["gt_centers"].shape[1] == 2 and s["gt_centers"].dtype == np.float32
    assert np.isfinite(s["scans"]).all() and (s["scans"] <= ds.sensor["max_range"] + 1e-4).all()
    m = s["meta"]
    assert len(m["visible"]) == len(s["gt_centers"]) and m["visible"].all()
    assert (m["num_points"] >= 5).all() and m["odom"].shape == (3, 3)
    if preset == "drow":
        assert np.rad2deg(s["scan_angles"][-1] - s["scan_angles"][0]) == pytest.approx(224.5, abs=1e-3)
        assert np.rad2deg(np.diff(s["scan_angles"])).mean() == pytest.approx(0.5, abs=1e-5)
    batch = collate([ds[0], ds[1]])
    assert tuple(batch["scans"].shape) == (2, 3, beams) and len(batch["gt_centers"]) == 2


def test_same_seed_same_samples_and_cache_does_not_matter():
    a = Sim2DLaser(num_samples=50, num_scans=4, seed=3)
    b = Sim2DLaser(num_samples=50, num_scans=4, seed=3, cache_size=0)
    for i in (0, 17, 49, 17):
        sa, sb = a[i], b[i]
        np.testing.assert_array_equal(sa["scans"], sb["scans"])
        np.testing.assert_array_equal(sa["gt_centers"], sb["gt_centers"])
    c = Sim2DLaser(num_samples=50, num_scans=4, seed=4)
    assert not np.array_equal(a[0]["scans"], c[0]["scans"])


def test_splits_never_share_a_scene_seed():
    seeds = {sp: {scene_seed(s, sp, i) for s in range(3) for i in range(500)} for sp in SPLITS}
    assert all(len(v) == 1500 for v in seeds.values())
    assert not (seeds["train"] & seeds["val"]) and not (seeds["train"] & seeds["test"]) \
        and not (seeds["val"] & seeds["test"])
    tr = Sim2DLaser(split="train", num_samples=5, seq_len=5)
    va = Sim2DLaser(split="val", num_samples=5, seq_len=5)
    assert not np.array_equal(tr[0]["scans"], va[0]["scans"])


def test_history_scans_are_earlier_frames_and_people_move_coherently():
    ds = Sim2DLaser(num_samples=60, seq_len=60, num_scans=5, label_every=1, label_filter="in_fov")
    s10, s11 = ds[10], ds[11]
    # Scan t of sample 11 is scan t+1 of sample 10 (same scene, one frame later).
    np.testing.assert_array_equal(s11["scans"][:-1], s10["scans"][1:])
    crowd = ds.scene(0)["crowd"]
    step = np.linalg.norm(np.diff(crowd.centers, axis=0), axis=-1)         # [S-1, N] metres per frame
    assert step.max() < 1.9 * ds.dt + 1e-6                                 # no teleporting
    assert step[:, crowd.walking].mean() > 0.2 * ds.dt                     # walkers really walk


def test_label_every_and_locate():
    ds = Sim2DLaser(num_samples=30, seq_len=20, label_every=5)
    assert ds.locate(0) == (0, 0) and ds.locate(3) == (0, 15) and ds.locate(4) == (1, 0)
    assert ds[5]["meta"]["frame_id"] == 5
    with pytest.raises(IndexError):
        ds.locate(30)


def test_people_are_hit_by_the_laser_where_labelled():
    ds = Sim2DLaser(num_samples=40, seq_len=20, label_filter="in_fov")
    n_visible = 0
    for i in range(0, 40, 4):
        s = ds[i]
        seq, frame = ds.locate(i)
        _, hit = ds.ideal_ranges(seq, 40 + frame)
        n_persons = ds.scene(seq)["crowd"].num_persons
        leg_hits = np.bincount(hit[(hit >= 0) & (hit < 2 * n_persons)] // 2, minlength=n_persons)
        vis = np.zeros(n_persons, bool)
        vis[s["meta"]["person_ids"][s["meta"]["visible"]]] = True
        # Legs lie within 0.5 m of the centre, so a person whose legs take >= 8 beams is visible ...
        in_fov = np.zeros(n_persons, bool)
        in_fov[s["meta"]["person_ids"]] = True
        assert vis[(leg_hits >= 8) & in_fov].all()
        # ... and a visible person (>= 5 points within 0.5 m, any surface) almost always has a leg hit.
        assert (leg_hits[vis] > 0).mean() > 0.8
        n_visible += vis.sum()
    assert n_visible > 0


@pytest.mark.parametrize("bad", [dict(split="dev"), dict(label_filter="all"), dict(num_scans=0),
                                 dict(sensor=dict(foo=1)), dict(preset="velodyne")])
def test_bad_config_raises_clear_errors(bad):
    with pytest.raises((ValueError, KeyError)) as err:
        Sim2DLaser(**bad)
    assert any(str(v) in str(err.value) for v in list(bad.values()) + list(bad.keys()))


def test_sample_cache_returns_independent_copies():
    ds = Sim2DLaser(num_samples=4, seq_len=4, cache_samples=True)
    a = ds[1]
    a["scans"][:] = -1.0                          # a transform editing in place
    b = ds[1]
    assert (b["scans"] > 0).all()
    np.testing.assert_array_equal(b["scans"], Sim2DLaser(num_samples=4, seq_len=4)[1]["scans"])
    with pytest.raises(IndexError):
        ds[4]
