"""A tiny dataset in nuScenes layout (v1.0-mini tables + LIDAR_TOP files) written by the tests.

Scene ``scene-0103`` (in the devkit's ``mini_val`` split) has two keyframes 0.5 s apart and two
sweeps between them, with the ego vehicle driving and turning. Keyframe 1 is the real LIDAR_TOP
cloud from ``../shared/data/nuscenes`` (when present); the sweeps and keyframe 2 hold a static
landmark cluster, written in each sensor's own frame from its global coordinates, so accumulating
sweeps is only right if the ego poses are applied.
"""
import json
import os
import shutil

import numpy as np

from lidar3d.datasets.io import write_points_bin
from lidar3d.datasets.nuscenes_geometry import matrix_to_quaternion, pose_matrix, yaw_rotation

REAL_LIDAR = "samples/LIDAR_TOP/n015-2018-07-24-11-22-45+0800__LIDAR_TOP__1532402927647951.pcd.bin"
LANDMARK = np.array([1010.0, 2004.0, 1.0])       # global centre of the static landmark cluster
T0 = 1532402927647951


def _q(yaw):
    return matrix_to_quaternion(yaw_rotation(np.array([yaw]))[0]).tolist()


def build(root, shared_data=None, seed=0):
    rng = np.random.default_rng(seed)
    os.makedirs(os.path.join(root, "v1.0-mini"), exist_ok=True)
    for sub in ("samples/LIDAR_TOP", "sweeps/LIDAR_TOP", "maps"):
        os.makedirs(os.path.join(root, sub), exist_ok=True)
    open(os.path.join(root, "maps", "fixture.png"), "wb").write(b"\x89PNG\r\n\x1a\n")
    lidar_cs = dict(token="cs_lidar", sensor_token="sensor_lidar", translation=[0.94, 0.0, 1.84],
                    rotation=_q(-np.pi / 2), camera_intrinsic=[])
    # ego drives along +x at 8 m/s while turning at 0.4 rad/s; 4 LIDAR_TOP records at t = 0, 1/6, 2/6, 0.5 s
    times = [T0 + int(dt * 1e6) for dt in (0.0, 1 / 6, 2 / 6, 0.5)]
    poses, sds = [], []
    for k, t in enumerate(times):
        dt = (t - T0) * 1e-6
        poses.append(dict(token=f"pose{k}", timestamp=t, translation=[1000.0 + 8 * dt, 2000.0 + 0.5 * dt, 0.0],
                          rotation=_q(0.1 + 0.4 * dt)))
    key = {0: "s1", 3: "s2"}
    names = []
    for k, t in enumerate(times):
        folder = "samples" if k in key else "sweeps"
        names.append(f"{folder}/LIDAR_TOP/fixture__LIDAR_TOP__{t}.pcd.bin")
        sds.append(dict(token=f"sd{k}", sample_token=key.get(k, "s2"), ego_pose_token=f"pose{k}",
                        calibrated_sensor_token="cs_lidar", timestamp=t, fileformat="pcd", is_key_frame=k in key,
                        height=0, width=0, filename=names[k], prev=f"sd{k - 1}" if k else "",
                        next=f"sd{k + 1}" if k < 3 else ""))
    l2e = pose_matrix(lidar_cs["translation"], lidar_cs["rotation"])
    landmark = LANDMARK + rng.uniform(-0.5, 0.5, (300, 3))
    lidar2global = []
    for k in range(4):
        m = pose_matrix(poses[k]["translation"], poses[k]["rotation"]) @ l2e
        lidar2global.append(m)
        inv = np.linalg.inv(m)
        local = landmark @ inv[:3, :3].T + inv[:3, 3]
        cloud = np.concatenate([local, rng.uniform(0, 255, (300, 1)), np.full((300, 1), 5.0)], axis=1)
        if k == 0 and shared_data is not None:
            shutil.copy(os.path.join(shared_data, "nuscenes", REAL_LIDAR), os.path.join(root, names[0]))
        else:
            write_points_bin(os.path.join(root, names[k]), cloud)
    # keyframe-1 car: around a real point cluster 8-30 m away (or the landmark without real data)
    if shared_data is not None:
        pts = np.fromfile(os.path.join(shared_data, "nuscenes", REAL_LIDAR), dtype=np.float32).reshape(-1, 5)
        rng_xy = np.hypot(pts[:, 0], pts[:, 1])
        anchor = pts[np.flatnonzero((rng_xy > 8) & (rng_xy < 30))[0], :3].astype(np.float64)
        car1 = anchor @ lidar2global[0][:3, :3].T + lidar2global[0][:3, 3]
    else:
        car1 = LANDMARK - np.array([1.0, 0.0, 0.0])
    car2 = LANDMARK.copy()
    tables = dict(
        category=[dict(token="cat_car", name="vehicle.car", description=""),
                  dict(token="cat_ped", name="human.pedestrian.adult", description=""),
                  dict(token="cat_debris", name="movable_object.debris", description="")],
        attribute=[dict(token="attr_moving", name="vehicle.moving", description=""),
                   dict(token="attr_standing", name="pedestrian.standing", description="")],
        visibility=[dict(token="4", level="v80-100", description="")],
        sensor=[dict(token="sensor_lidar", channel="LIDAR_TOP", modality="lidar")],
        calibrated_sensor=[lidar_cs], ego_pose=poses,
        log=[dict(token="log0", logfile="fixture", vehicle="n015", date_captured="2018-07-24", location="singapore-onenorth")],
        map=[dict(token="map0", category="semantic_prior", filename="maps/fixture.png", log_tokens=["log0"])],
        scene=[dict(token="scene0", log_token="log0", nbr_samples=2, first_sample_token="s1", last_sample_token="s2",
                    name="scene-0103", description="fixture")],
        sample=[dict(token="s1", timestamp=times[0], prev="", next="s2", scene_token="scene0"),
                dict(token="s2", timestamp=times[3], prev="s1", next="", scene_token="scene0")],
        sample_data=sds,
        instance=[dict(token="inst_car", category_token="cat_car", nbr_annotations=2, first_annotation_token="a1",
                       last_annotation_token="a2"),
                  dict(token="inst_ped", category_token="cat_ped", nbr_annotations=1, first_annotation_token="a3",
                       last_annotation_token="a3"),
                  dict(token="inst_debris", category_token="cat_debris", nbr_annotations=1,
                       first_annotation_token="a4", last_annotation_token="a4")],
        sample_annotation=[
            dict(token="a1", sample_token="s1", instance_token="inst_car", visibility_token="4",
                 attribute_tokens=["attr_moving"], translation=car1.tolist(), size=[2.0, 4.0, 2.0],
                 rotation=_q(0.3), prev="", next="a2", num_lidar_pts=20, num_radar_pts=0),
            dict(token="a2", sample_token="s2", instance_token="inst_car", visibility_token="4",
                 attribute_tokens=["attr_moving"], translation=car2.tolist(), size=[2.0, 4.0, 2.0],
                 rotation=_q(0.3), prev="a1", next="", num_lidar_pts=300, num_radar_pts=0),
            dict(token="a3", sample_token="s2", instance_token="inst_ped", visibility_token="4",
                 attribute_tokens=["attr_standing"], translation=(LANDMARK + [5.0, 5.0, 0.0]).tolist(),
                 size=[0.6, 0.6, 1.7], rotation=_q(0.0), prev="", next="", num_lidar_pts=0, num_radar_pts=0),
            dict(token="a4", sample_token="s2", instance_token="inst_debris", visibility_token="4",
                 attribute_tokens=[], translation=(LANDMARK + [-5.0, 0.0, 0.0]).tolist(), size=[1.0, 1.0, 1.0],
                 rotation=_q(0.0), prev="", next="", num_lidar_pts=10, num_radar_pts=0)])
    for name, records in tables.items():
        with open(os.path.join(root, "v1.0-mini", f"{name}.json"), "w") as f:
            json.dump(records, f)
    return dict(lidar2global=lidar2global, landmark=landmark, car1=car1, car2=car2, times=times)
