"""Sim3DLidar: spinning multi-beam LiDAR scenes with 7-DoF boxes, plus the same scene seen by a 2D laser
at lower-leg height and by a calibrated pinhole camera with a noisy person detector.

Worlds (:mod:`.outdoor_scene`): a campus plaza for the JRDB-like preset (two 16-beam LiDARs at two
heights on a robot, people everywhere), a street for the nuScenes-like preset (one 32-beam LiDAR on a
car, parked and moving cars, pedestrians on the sidewalks). Agents move between frames, so a sample
index is (sequence, frame) as in :class:`.sim2d_laser.Sim2DLaser`.

Frame of a sample: the ego frame, x forward, y left, z up, with its origin ``frame_height`` above the
ground (nuScenes-like: at the LiDAR, 1.84 m; JRDB-like: the robot base, assumed 0.75 m; ground at
``meta['ground_z']``). Sample keys:

- ``points [N, 4]`` (x, y, z, intensity in [0, 1]; ``with_ring=True`` adds the beam index),
  ``pts_semantic_mask [N]`` (``SEM_CLASSES``), ``pts_instance_mask [N]`` (index into ``gt_boxes``, -1);
- ``gt_boxes [M, 7]`` (gravity centre, dx dy dz, yaw; ``[M, 9]`` with vx, vy when ``with_velocity``),
  ``gt_labels [M]`` (index into ``classes``),
  ``meta['num_lidar_points'] [M]``;
- 2D laser: ``scans [T, P]``, ``scan_angles [P]``, ``gt_centers [K, 2]`` (persons, laser frame = ego
  frame shifted down to the laser), ``meta['visible'] [K]`` (>= 5 laser points within 0.5 m),
  ``meta['center_box_index'] [K]`` (index into ``gt_boxes`` or -1);
- camera: ``gt_bboxes_2d [J, 4]`` (x1, y1, x2, y2 px, persons whose box is at least ``min_visible``
  unoccluded), ``meta['image_detections']`` (``boxes [D, 4]``, ``scores [D]``, ``source [D]``: index into
  ``gt_bboxes_2d`` or -1 for false positives), ``meta['calib']``: ``K``, ``image_size (W, H)``,
  ``T_cam_from_lidar``, ``T_laser_from_lidar``, ``T_cam_from_laser`` (4 x 4, camera x right, y down, z forward).
"""
from __future__ import annotations

import copy
from typing import Any, Dict, Optional, Sequence, Tuple

import numpy as np

from ...registry import DATASETS
from ..base import BaseDataset
from .articulated import car_primitives, cyclist_primitives, person_primitives
from .laser2d_presets import beam_angles, laser2d_preset
from .lru import LRUCache, SampleCache
from .outdoor_scene import SEM, SEM_CLASSES, make_outdoor_world
from .pinhole_camera import box_corners_3d, image_boxes, make_extrinsics, make_intrinsics, noisy_detector, \
    visible_fraction
from .raycast2d import cast_rays_2d, rectangle_segments
from .raycast3d import Primitives, RayGrid, cast_grid
from .scan_noise import apply_scan_noise
from .seeding import scene_rng, split_code
from .sim2d_laser import count_points_near

CLASSES = ("car", "pedestrian", "cyclist")
_INST_NONE = 99999  # owner id = semantic * 100000 + instance; 99999 = no instance
_REFLECTIVITY = np.array([0.15, 0.35, 0.25, 0.6, 0.7, 0.35, 0.45, 0.4])  # per SEM_CLASSES
HISTORY_STEPS = 20

LIDAR3D_PRESETS: Dict[str, Dict[str, Any]] = {
    # JRDB: two Velodyne VLP-16 (+-15 deg, 2 deg spacing) on the upper and lower robot body; the upper one
    # 0.335 m above the base frame and the lower one 0.135 m below it (JRDB calibration).
    "jrdb": dict(world="campus", frame_height=0.75, rate_hz=10.0, max_range=60.0, range_noise=0.02,
                 dropout_prob=0.03, lidars=[dict(name="upper", height=1.085, fov=(-15.0, 15.0), beams=16, cols=1800),
                                            dict(name="lower", height=0.615, fov=(-15.0, 15.0), beams=16, cols=1800)],
                 laser=dict(preset="jrdb", height=0.35), people=(8, 35), cars=(0, 3), cyclists=(0, 3),
                 camera=dict(width=752, height=480, hfov=76.0, position=(0.0, 0.0, 0.3), yaw=0.0),
                 max_box_range=30.0),
    # nuScenes: one 32-beam LiDAR (+10.67 to -30.67 deg) 1.84 m above the ground on a car.
    "nuscenes": dict(world="street", frame_height=1.84, rate_hz=10.0, max_range=70.0, range_noise=0.02,
                     dropout_prob=0.05, lidars=[dict(name="top", height=1.84, fov=(-30.67, 10.67), beams=32, cols=1084)],
                     laser=dict(preset="jrdb", height=0.35), people=(6, 30), cars=(4, 16), cyclists=(0, 4),
                     camera=dict(width=1600, height=900, hfov=64.5, position=(1.5, 0.0, -0.3), yaw=0.0),
                     max_box_range=50.0),
}


def lidar3d_preset(name: str) -> Dict[str, Any]:
    if name not in LIDAR3D_PRESETS:
        raise KeyError(f"unknown 3D LiDAR preset {name!r}; known: {sorted(LIDAR3D_PRESETS)}")
    return copy.deepcopy(LIDAR3D_PRESETS[name])


def _rot(yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s], [s, c]])


@DATASETS.register()
class Sim3DLidar(BaseDataset):
    """Seeded multi-beam LiDAR sequences with boxes, a paired 2D laser and a camera (module docstring).

    Args:
        preset: 'jrdb' or 'nuscenes'; ``sensor=dict(...)`` overrides preset keys (e.g. ``max_range``).
        split, num_samples, seed, seq_len, label_every: as in :class:`Sim2DLaser`.
        classes: labelled classes, a subset of ('car', 'pedestrian', 'cyclist') (JRDB: ('pedestrian',)).
        min_box_points: boxes with fewer LiDAR points are dropped; max_box_range: and farther ones (m).
        num_scans, scan_stride: 2D laser history; label_filter: 'in_fov' | 'visible' for ``gt_centers``.
        min_visible: camera boxes need this unoccluded fraction; image_detector: kwargs of
            :func:`.pinhole_camera.noisy_detector`; with_ring: add the beam index as a feature;
            with_velocity: ``gt_boxes [M, 9]`` with (vx, vy) in m/s, like the nuScenes loader.
        cache_size: simulated sequences kept; cache_samples: keep every generated sample in memory.
    """

    def __init__(self, preset: str = "jrdb", split: str = "train", num_samples: int = 200, seed: int = 0,
                 seq_len: int = 50, label_every: int = 1, classes: Sequence[str] = CLASSES,
                 min_box_points: int = 1, max_box_range: Optional[float] = None, num_scans: int = 1,
                 scan_stride: int = 1, label_filter: str = "in_fov", min_visible: float = 0.2,
                 image_detector: Optional[Dict[str, Any]] = None, with_ring: bool = False,
                 with_velocity: bool = False,
                 sensor: Optional[Dict[str, Any]] = None, cache_size: int = 64, cache_samples: bool = False,
                 pipeline=None, test_mode: bool = False):
        super().__init__(pipeline=pipeline, test_mode=test_mode)
        self._sample_cache = SampleCache(cache_samples)
        split_code(split)
        self.preset_name = preset
        self.cfg = lidar3d_preset(preset)
        for k, v in (sensor or {}).items():
            if k not in self.cfg:
                raise KeyError(f"Sim3DLidar: unknown sensor key {k!r}; known: {sorted(self.cfg)}")
            self.cfg[k] = v
        bad = [c for c in classes if c not in CLASSES]
        if bad or not classes:
            raise ValueError(f"Sim3DLidar: classes must be a non-empty subset of {CLASSES}, got {list(classes)}")
        if label_filter not in ("in_fov", "visible"):
            raise ValueError(f"Sim3DLidar: label_filter must be 'in_fov' or 'visible', got {label_filter!r}")
        for name, v in dict(num_samples=num_samples, seq_len=seq_len, label_every=label_every,
                            num_scans=num_scans, scan_stride=scan_stride).items():
            if int(v) < 1:
                raise ValueError(f"Sim3DLidar: {name} must be >= 1, got {v}")
        self.CLASSES = tuple(classes)
        self.split, self.seed, self.num_samples = split, int(seed), int(num_samples)
        self.seq_len, self.label_every = int(seq_len), int(label_every)
        self.samples_per_seq = max(self.seq_len // self.label_every, 1)
        self.min_box_points = int(min_box_points)
        self.max_box_range = float(max_box_range if max_box_range is not None else self.cfg["max_box_range"])
        self.num_scans, self.scan_stride, self.label_filter = int(num_scans), int(scan_stride), label_filter
        self.min_visible, self.with_ring, self.with_velocity = float(min_visible), bool(with_ring), bool(with_velocity)
        self.detector_args = dict(image_detector or {})
        self.dt = 1.0 / self.cfg["rate_hz"]
        self.laser = laser2d_preset(self.cfg["laser"]["preset"])
        self.laser_height = float(self.cfg["laser"]["height"])
        self.scan_angles = beam_angles(self.laser["num_beams"], self.laser["fov_deg"])
        cam = self.cfg["camera"]
        self.image_size = (int(cam["width"]), int(cam["height"]))
        self.K = make_intrinsics(cam["width"], cam["height"], cam["hfov"])
        self.T_cam_from_lidar = make_extrinsics(np.asarray(cam["position"], dtype=np.float64), cam["yaw"])
        self.T_laser_from_lidar = np.eye(4)
        self.T_laser_from_lidar[2, 3] = -(self.laser_height - self.cfg["frame_height"])
        self.T_cam_from_laser = self.T_cam_from_lidar @ np.linalg.inv(self.T_laser_from_lidar)
        self._worlds = LRUCache(cache_size)

    def __len__(self) -> int:
        return self.num_samples

    @property
    def metainfo(self) -> Dict[str, Any]:
        return dict(super().metainfo, semantic_classes=SEM_CLASSES)

    def locate(self, index: int) -> Tuple[int, int]:
        if not 0 <= index < self.num_samples:
            raise IndexError(f"Sim3DLidar index {index} out of range [0, {self.num_samples})")
        seq, k = divmod(int(index), self.samples_per_seq)
        return seq, k * self.label_every

    def world(self, seq: int):
        def make():
            rng = scene_rng(self.seed, self.split, seq)
            c = self.cfg
            return make_outdoor_world(rng, c["world"], HISTORY_STEPS + self.seq_len, self.dt, people=c["people"],
                                      cars=c["cars"], cyclists=c["cyclists"])
        return self._worlds.get(seq, make)

    # ---------------------------------------------------------------- geometry of one time step
    def objects(self, seq: int, step: int) -> Dict[str, Any]:
        """World primitives and labelled objects at ``step``: Primitives, buildings, boxes [O, 7]
        (world), class names [O], and per-person data."""
        w = self.world(seq)
        car_xy, car_yaw = w.cars_at(step)
        car_parts, car_box = car_primitives(car_xy, car_yaw, w.car_dims)
        cyl_p, ped_torso, ped_head, ped_box = person_primitives(w.crowd, w.shapes, step)
        cyc_xy, cyc_yaw, cyc_phase = w.cyclists_at(step)
        cyc_legs, cyc_parts, cyc_head, cyc_box = cyclist_primitives(cyc_xy, cyc_yaw, cyc_phase)
        nc, npd, ny = len(car_box), len(ped_box), len(cyc_box)
        inst = np.arange(nc + npd + ny)
        car_i, ped_i, cyc_i = inst[:nc], inst[nc:nc + npd], inst[nc + npd:]

        def oid(sem, ins):
            return (sem * 100000 + ins).astype(np.int64)

        none = lambda n: np.full(n, _INST_NONE)  # noqa: E731
        prims = Primitives(
            boxes=np.concatenate([w.boxes, car_parts.reshape(-1, 7), ped_torso, cyc_parts.reshape(-1, 7)]),
            box_id=np.concatenate([oid(w.box_sem, none(len(w.boxes))), oid(SEM["car"], np.repeat(car_i, 2)),
                                   oid(SEM["pedestrian"], ped_i), oid(SEM["cyclist"], np.repeat(cyc_i, 2))]),
            cylinders=np.concatenate([w.cylinders, cyl_p.reshape(-1, 5), cyc_legs.reshape(-1, 5)]),
            cylinder_id=np.concatenate([oid(w.cylinder_sem, none(len(w.cylinders))),
                                        oid(SEM["pedestrian"], np.repeat(ped_i, 4)),
                                        oid(SEM["cyclist"], np.repeat(cyc_i, 2))]),
            spheres=np.concatenate([w.spheres, ped_head, cyc_head]),
            sphere_id=np.concatenate([oid(w.sphere_sem, none(len(w.spheres))), oid(SEM["pedestrian"], ped_i),
                                      oid(SEM["cyclist"], cyc_i)]))
        boxes = np.concatenate([car_box, ped_box, cyc_box]).reshape(-1, 7)
        heading = lambda yaw_: np.stack([np.cos(yaw_), np.sin(yaw_)], -1)  # noqa: E731
        ped_v = w.crowd.speeds[step].astype(np.float64)[:, None] * heading(w.crowd.headings[step].astype(np.float64))
        velocities = np.concatenate([w.car_speed[:, None] * heading(car_yaw), ped_v,
                                     w.cyc_speed[:, None] * heading(cyc_yaw)]).reshape(-1, 2)
        with_buildings = Primitives(np.concatenate([w.buildings, prims.boxes]),
                                    np.concatenate([oid(SEM["building"], none(len(w.buildings))), prims.box_id]),
                                    prims.cylinders, prims.cylinder_id, prims.spheres, prims.sphere_id)
        names = np.array(["car"] * nc + ["pedestrian"] * npd + ["cyclist"] * ny)
        return dict(prims=prims, prims_with_buildings=with_buildings, person_parts=(cyl_p, ped_torso, ped_head),
                    buildings=w.buildings, building_id=oid(SEM["building"], none(len(w.buildings))),
                    boxes=boxes, velocities=velocities, names=names, person_slice=slice(nc, nc + npd), ego=w.ego[step])

    def lidar_points(self, seq: int, step: int, obj: Dict[str, Any]):
        """World points [N, 3], semantic [N], object index [N] (-1), ring [N] and range [N] of all LiDARs."""
        ego = obj["ego"]
        pts, sem, ins, ring, rng_ = [], [], [], [], []
        rng = scene_rng(self.seed, self.split, seq, 2, step)
        row0 = 0
        for lid in self.cfg["lidars"]:
            el = np.deg2rad(np.linspace(lid["fov"][0], lid["fov"][1], lid["beams"]))
            grid = RayGrid(np.r_[ego[:2], lid["height"]], el, ego[2] + rng.uniform(0, 2 * np.pi / lid["cols"]),
                           lid["cols"])
            dirs, t, owner = cast_grid(grid, obj["prims_with_buildings"], ground_z=0.0,
                                       ground_id=SEM["ground"] * 100000 + _INST_NONE, max_range=self.cfg["max_range"])
            keep = np.isfinite(t) & (rng.random(len(t)) >= self.cfg["dropout_prob"])
            idx = np.nonzero(keep)[0]
            tt = t[idx] + rng.normal(0, self.cfg["range_noise"], len(idx))
            pts.append(grid.origin + tt[:, None] * dirs[idx])
            sem.append(owner[idx] // 100000)
            i = owner[idx] % 100000
            ins.append(np.where(i == _INST_NONE, -1, i))
            ring.append(row0 + idx // lid["cols"])
            rng_.append(tt)
            row0 += lid["beams"]
        return (np.concatenate(pts), np.concatenate(sem), np.concatenate(ins), np.concatenate(ring),
                np.concatenate(rng_))

    def laser_scan(self, seq: int, step: int, obj: Optional[Dict[str, Any]] = None) -> np.ndarray:
        """The 2D laser scan [P] at ``step``: the horizontal cut of the world at the laser height."""
        obj = obj or self.objects(seq, step)
        h = self.laser_height
        p = obj["prims"]
        cyl = p.cylinders[(p.cylinders[:, 2] <= h) & (p.cylinders[:, 3] >= h)]
        sph = p.spheres[np.abs(p.spheres[:, 2] - h) < p.spheres[:, 3]]
        circles = np.concatenate([cyl[:, [0, 1, 4]], np.c_[sph[:, :2], np.sqrt(sph[:, 3] ** 2 - (sph[:, 2] - h) ** 2)]])
        boxes = np.concatenate([p.boxes, obj["buildings"]])
        boxes = boxes[np.abs(boxes[:, 2] - h) <= boxes[:, 5] / 2]
        segments = rectangle_segments(boxes[:, :2], boxes[:, 3:5], boxes[:, 6])
        ego = obj["ego"]
        ranges, _ = cast_rays_2d(ego[:2], ego[2] + self.scan_angles.astype(np.float64), circles, segments)
        rng = scene_rng(self.seed, self.split, seq, 3, step)
        s = self.laser
        return apply_scan_noise(ranges, rng, range_noise=s["range_noise"], dropout_prob=s["dropout_prob"],
                                mixed_pixel_prob=s["mixed_pixel_prob"], max_range=s["max_range"],
                                min_range=s["min_range"])

    def to_ego(self, xyz: np.ndarray, ego: np.ndarray) -> np.ndarray:
        """World points [N, 3] into the sample frame of ego pose (x, y, yaw)."""
        xy = (xyz[:, :2] - ego[:2]) @ _rot(ego[2])
        return np.c_[xy, xyz[:, 2] - self.cfg["frame_height"]]

    # ------------------------------------------------------------------------------- samples
    def get_sample(self, index: int) -> Dict[str, Any]:
        return self._sample_cache.get(int(index), lambda: self._generate(int(index)))

    def _generate(self, index: int) -> Dict[str, Any]:
        seq, frame = self.locate(index)
        step = HISTORY_STEPS + frame
        obj = self.objects(seq, step)
        ego = obj["ego"]
        wpts, sem, ins, ring, dist = self.lidar_points(seq, step, obj)
        pts = self.to_ego(wpts, ego)
        rng = scene_rng(self.seed, self.split, seq, 4, step)
        intensity = np.clip(_REFLECTIVITY[sem] * np.exp(-dist / 60.0) + rng.normal(0, 0.03, len(sem)), 0, 1)
        feats = [pts, intensity[:, None]] + ([ring[:, None].astype(np.float64)] if self.with_ring else [])
        points = np.concatenate(feats, axis=1).astype(np.float32)

        # Boxes in the ego frame; keep labelled classes with enough points, within range.
        boxes_w = obj["boxes"]
        boxes = boxes_w.copy()
        boxes[:, :3] = self.to_ego(boxes_w[:, :3], ego)
        boxes[:, 6] = np.angle(np.exp(1j * (boxes_w[:, 6] - ego[2])))
        if self.with_velocity:  # absolute velocity (m/s) in the ego frame's axes, as the nuScenes loader gives it
            boxes = np.concatenate([boxes, obj["velocities"] @ _rot(ego[2])], axis=1)
        n_pts = np.bincount(ins[ins >= 0], minlength=len(boxes))
        labelled = np.isin(obj["names"], self.CLASSES)
        keep = labelled & (n_pts >= self.min_box_points) & (np.hypot(boxes[:, 0], boxes[:, 1]) <= self.max_box_range)
        new_index = np.full(len(boxes) + 1, -1)
        new_index[np.nonzero(keep)[0]] = np.arange(keep.sum())
        inst_mask = new_index[ins]                          # ins == -1 reads the trailing -1
        gt_labels = np.array([self.CLASSES.index(n) for n in obj["names"][keep]], dtype=np.int64)

        # 2D laser: history of scans, person centres in the laser frame, visibility.
        steps = np.maximum(step - self.scan_stride * np.arange(self.num_scans)[::-1], 0)
        scans = np.stack([self.laser_scan(seq, int(s), obj if s == step else None) for s in steps])
        ps = obj["person_slice"]
        centers = boxes[ps, :2]
        in_fov = np.hypot(centers[:, 0], centers[:, 1]) < self.laser["max_range"]
        if self.laser["fov_deg"] < 360:
            in_fov &= np.abs(np.arctan2(centers[:, 1], centers[:, 0])) <= np.deg2rad(self.laser["fov_deg"]) / 2
        num_laser = count_points_near(scans[-1], self.scan_angles, centers, 0.5, self.laser["max_range"])
        visible = num_laser >= 5
        sel = in_fov & visible if self.label_filter == "visible" else in_fov
        person_ids = np.arange(ps.start, ps.stop)

        # Camera: person boxes with occlusion by nearer objects, and the noisy detector.
        occluders = np.concatenate([boxes[:, :7], self._static_occluders(obj, ego)])
        corners = box_corners_3d(occluders)
        corners[ps] = self._person_part_corners(obj, ego)     # people: the tighter hull of their body parts
        cbox, cdepth, cok = image_boxes(corners, self.K, self.T_cam_from_lidar, self.image_size)
        vis_frac = visible_fraction(cbox, cdepth, cok, self.image_size, cell=max(8, self.image_size[0] // 94))
        cam_sel = np.zeros(len(occluders), bool)
        cam_sel[person_ids] = cok[person_ids] & (vis_frac[person_ids] >= self.min_visible)
        cam_idx = np.nonzero(cam_sel)[0]
        gt_2d = cbox[cam_idx].astype(np.float32)
        det = noisy_detector(scene_rng(self.seed, self.split, seq, 5, step), gt_2d, vis_frac[cam_idx],
                             self.image_size, **self.detector_args)

        calib = dict(K=self.K.astype(np.float32), image_size=self.image_size,
                     T_cam_from_lidar=self.T_cam_from_lidar.astype(np.float32),
                     T_laser_from_lidar=self.T_laser_from_lidar.astype(np.float32),
                     T_cam_from_laser=self.T_cam_from_laser.astype(np.float32),
                     laser_height=self.laser_height, ground_z=-self.cfg["frame_height"])
        meta = dict(dataset="Sim3DLidar", preset=self.preset_name, split=self.split, seq_id=seq, frame_id=frame,
                    sample_idx=int(index), world=self.world(seq).kind, ground_z=-self.cfg["frame_height"],
                    classes=self.CLASSES, semantic_classes=SEM_CLASSES, num_lidar_points=n_pts[keep],
                    object_ids=np.nonzero(keep)[0], visible=visible[sel], num_laser_points=num_laser[sel],
                    center_box_index=new_index[person_ids[sel]], camera_box_index=new_index[cam_idx],
                    camera_visible_fraction=vis_frac[cam_idx].astype(np.float32), image_detections=det,
                    calib=calib, ego_pose=ego.astype(np.float32), dt=self.dt, no_return_value=self.laser["max_range"])
        return dict(points=points, pts_semantic_mask=sem.astype(np.int64), pts_instance_mask=inst_mask.astype(np.int64),
                    gt_boxes=boxes[keep].astype(np.float32), gt_labels=gt_labels, scans=scans,
                    scan_angles=self.scan_angles.copy(), gt_centers=centers[sel].astype(np.float32),
                    gt_bboxes_2d=gt_2d, meta=meta)

    def _person_part_corners(self, obj, ego) -> np.ndarray:
        """[Np, 8, 3] (ego frame): corners of the axis-aligned hull of each person's limbs, torso and head
        in the person's own frame, which bounds the body far tighter than the box of all gait poses."""
        cyl, torso, head = obj["person_parts"]
        n = len(torso)
        if n == 0:
            return np.zeros((0, 8, 3))
        r = cyl[..., 4:5]
        lo = [np.concatenate([cyl[..., :2] - r, cyl[..., 2:3]], -1), torso[:, None, :3] - torso[:, None, 3:6] / 2,
              head[:, None, :3] - head[:, None, 3:4]]
        hi = [np.concatenate([cyl[..., :2] + r, cyl[..., 3:4]], -1), torso[:, None, :3] + torso[:, None, 3:6] / 2,
              head[:, None, :3] + head[:, None, 3:4]]
        # limbs and head are round, so their world AABBs are exact; the torso box is rotated: use its corners
        tc = box_corners_3d(torso)                                                   # [Np, 8, 3]
        pts_lo = np.concatenate([lo[0], lo[2], tc], 1)
        pts_hi = np.concatenate([hi[0], hi[2], tc], 1)
        pts = np.concatenate([pts_lo, pts_hi, np.concatenate([pts_lo[..., :1], pts_hi[..., 1:2], pts_lo[..., 2:]], -1),
                              np.concatenate([pts_hi[..., :1], pts_lo[..., 1:2], pts_hi[..., 2:]], -1)], 1)
        flat = self.to_ego(pts.reshape(-1, 3), ego).reshape(n, -1, 3)
        # 8 corners of the ego-frame AABB of all those points: the projection of a hull of the hull
        mn, mx = flat.min(1), flat.max(1)
        sign = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
        return np.where(sign[None].astype(bool), mx[:, None], mn[:, None])

    def _static_occluders(self, obj, ego) -> np.ndarray:
        """Boxes [S, 7] (ego frame) around static cylinders (trunks, poles, bins) that can hide people."""
        cyl = obj["prims"].cylinders  # static cylinders come first in the list
        n_static = int((obj["prims"].cylinder_id % 100000 == _INST_NONE).sum())
        cyl = cyl[:n_static]
        b = np.c_[cyl[:, :2], (cyl[:, 2] + cyl[:, 3]) / 2, 2 * cyl[:, 4], 2 * cyl[:, 4], cyl[:, 3] - cyl[:, 2],
                  np.zeros(len(cyl))]
        b[:, :3] = self.to_ego(b[:, :3], ego)
        return b
