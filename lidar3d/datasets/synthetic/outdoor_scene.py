"""Outdoor worlds for the 3D LiDAR simulator: a campus plaza (JRDB-like) or a street (nuScenes-like).

A world is static geometry (buildings as large boxes, trees, poles, bollards, benches, bins, bushes,
parked cars) plus agents over a sequence: pedestrians (:mod:`.crowd` with 3D bodies from
:mod:`.articulated`), cyclists and cars on straight paths, and the ego platform (a robot in the plaza,
a car on the street). Ground is the plane z = 0; world x/y in metres.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List

import numpy as np

from .articulated import person_shapes
from .crowd import CrowdTrack, simulate_crowd, simulate_robot
from .indoor_layout import Layout2D

SEM_CLASSES = ("ground", "building", "vegetation", "pole", "car", "pedestrian", "cyclist", "other")
SEM = {c: i for i, c in enumerate(SEM_CLASSES)}


@dataclass
class OutdoorWorld:
    """Static geometry and agent trajectories of one sequence (see module docstring).

    buildings [D, 7] boxes; static boxes/cylinders/spheres with semantic ids; cars: xy0 [Nc, 2],
    yaw [Nc], speed [Nc] m/s, dims [Nc, 3], wrap (x extent of the road, cars re-enter at the far end);
    cyclists: xy0, yaw, speed, path bounds lo/hi along their heading (they turn around at the ends);
    crowd + body shapes; ego poses [S, 3].
    """

    kind: str
    buildings: np.ndarray
    boxes: np.ndarray
    box_sem: np.ndarray
    cylinders: np.ndarray
    cylinder_sem: np.ndarray
    spheres: np.ndarray
    sphere_sem: np.ndarray
    car_xy0: np.ndarray
    car_yaw: np.ndarray
    car_speed: np.ndarray
    car_dims: np.ndarray
    road_wrap: float
    cyc_xy0: np.ndarray
    cyc_yaw: np.ndarray
    cyc_speed: np.ndarray
    cyc_span: np.ndarray
    crowd: CrowdTrack
    shapes: Dict[str, np.ndarray]
    ego: np.ndarray
    dt: float

    def cars_at(self, step: int):
        """Car positions [Nc, 2] and yaws at ``step`` (moving cars wrap along the road)."""
        t = step * self.dt
        fwd = np.stack([np.cos(self.car_yaw), np.sin(self.car_yaw)], -1)
        xy = self.car_xy0 + (self.car_speed * t)[:, None] * fwd
        half = self.road_wrap / 2
        xy[:, 0] = (xy[:, 0] + half) % self.road_wrap - half
        return xy, self.car_yaw.copy()

    def cyclists_at(self, step: int):
        """Cyclist positions [Ny, 2], yaws and pedal phases at ``step``: back and forth on their path."""
        t = step * self.dt
        fwd = np.stack([np.cos(self.cyc_yaw), np.sin(self.cyc_yaw)], -1)
        span = np.maximum(self.cyc_span, 1e-3)
        s = (self.cyc_speed * t) % (2 * span)
        back = s > span
        along = np.where(back, 2 * span - s, s)
        xy = self.cyc_xy0 + along[:, None] * fwd
        yaw = np.where(back, self.cyc_yaw + np.pi, self.cyc_yaw)
        return xy, yaw, self.cyc_speed * t / 0.35


def _concat_tracks(tracks: List[CrowdTrack]) -> CrowdTrack:
    fields = ("centers", "headings", "speeds", "phase")
    out = {f: np.concatenate([getattr(t, f) for t in tracks], axis=1) for f in fields}
    group_off = np.cumsum([0] + [max(t.group.max() + 1, 0) for t in tracks[:-1]])
    for f in ("leg_radius", "hip_half", "swing", "stance", "walking"):
        out[f] = np.concatenate([getattr(t, f) for t in tracks])
    out["group"] = np.concatenate([np.where(t.group >= 0, t.group + o, -1) for t, o in zip(tracks, group_off)])
    return CrowdTrack(**out)


def _buildings_around(rng, hx, hy, gap_prob=0.25):
    """Facades on the four sides of the box [-hx, hx] x [-hy, hy], as boxes outside it."""
    out = []
    for side in range(4):
        length = 2 * hx if side % 2 == 0 else 2 * hy
        pos = -length / 2
        while pos < length / 2:
            seg = rng.uniform(6, 20)
            if rng.random() > gap_prob:
                depth, height = rng.uniform(5, 15), rng.uniform(4, 15)
                inset = rng.uniform(0, 2)
                mid = pos + min(seg, length / 2 - pos) / 2
                size = min(seg, length / 2 - pos)
                if side == 0:
                    out.append([mid, -hy - inset - depth / 2, height / 2, size, depth, height, 0.0])
                elif side == 2:
                    out.append([mid, hy + inset + depth / 2, height / 2, size, depth, height, 0.0])
                elif side == 1:
                    out.append([hx + inset + depth / 2, mid, height / 2, depth, size, height, 0.0])
                else:
                    out.append([-hx - inset - depth / 2, mid, height / 2, depth, size, height, 0.0])
            pos += seg + rng.uniform(1, 6)
    return np.array(out).reshape(-1, 7)


class _Static:
    def __init__(self):
        self.boxes, self.box_sem, self.cyl, self.cyl_sem, self.sph, self.sph_sem, self.keep = [], [], [], [], [], [], []

    def tree(self, x, y, rng):
        r, h = rng.uniform(0.12, 0.25), rng.uniform(2.0, 3.5)
        self.cyl.append([x, y, 0.0, h, r]); self.cyl_sem.append(SEM["vegetation"])
        cr = rng.uniform(1.0, 2.2)
        self.sph.append([x, y, h + 0.6 * cr, cr]); self.sph_sem.append(SEM["vegetation"])
        self.keep.append([x, y, r + 0.3])

    def pole(self, x, y, rng, bollard=False):
        r, h = (rng.uniform(0.05, 0.1), rng.uniform(0.7, 1.0)) if bollard else (rng.uniform(0.05, 0.12), rng.uniform(3, 7))
        self.cyl.append([x, y, 0.0, h, r]); self.cyl_sem.append(SEM["pole"])
        self.keep.append([x, y, r + 0.3])

    def bench(self, x, y, yaw):
        self.boxes.append([x, y, 0.45 / 2 + 0.0, 1.6, 0.5, 0.45, yaw]); self.box_sem.append(SEM["other"])
        self.keep.append([x, y, 0.9])

    def bin(self, x, y, rng):
        r = rng.uniform(0.22, 0.35)
        self.cyl.append([x, y, 0.0, rng.uniform(0.8, 1.1), r]); self.cyl_sem.append(SEM["other"])
        self.keep.append([x, y, r + 0.3])

    def bush(self, x, y, rng):
        r = rng.uniform(0.4, 0.9)
        self.sph.append([x, y, 0.6 * r, r]); self.sph_sem.append(SEM["vegetation"])
        self.keep.append([x, y, r + 0.3])

    def arrays(self):
        return (np.array(self.boxes).reshape(-1, 7), np.array(self.box_sem, np.int64),
                np.array(self.cyl).reshape(-1, 5), np.array(self.cyl_sem, np.int64),
                np.array(self.sph).reshape(-1, 4), np.array(self.sph_sem, np.int64),
                np.array(self.keep).reshape(-1, 3))


def _scatter(rng, n, lo, hi):
    return np.c_[rng.uniform(lo[0], hi[0], n), rng.uniform(lo[1], hi[1], n)]


def make_outdoor_world(rng: np.random.Generator, kind: str, num_steps: int, dt: float,
                       people=(5, 30), cars=(0, 10), cyclists=(0, 3), ego_moving_prob: float = 0.5) -> OutdoorWorld:
    """Sample one sequence's world: ``kind`` 'campus' or 'street'."""
    st = _Static()
    n_people = int(rng.integers(people[0], people[1] + 1))
    n_cars = int(rng.integers(cars[0], cars[1] + 1))
    n_cyc = int(rng.integers(cyclists[0], cyclists[1] + 1))
    if kind == "campus":
        hx, hy = rng.uniform(12, 20), rng.uniform(8, 15)
        buildings = _buildings_around(rng, hx + 4, hy)
        area = 4 * hx * hy
        for p in _scatter(rng, rng.poisson(area / 120), (-hx + 1, -hy + 1), (hx - 1, hy - 1)):
            st.tree(*p, rng)
        for p in _scatter(rng, rng.poisson(area / 150), (-hx + 1, -hy + 1), (hx - 1, hy - 1)):
            st.pole(*p, rng)
        for p in _scatter(rng, rng.poisson(area / 100), (-hx + 1, -hy + 1), (hx - 1, hy - 1)):
            st.pole(*p, rng, bollard=True)
        for p in _scatter(rng, rng.poisson(area / 150), (-hx + 1, -hy + 1), (hx - 1, hy - 1)):
            st.bench(*p, rng.choice([0.0, np.pi / 2]))
        for p in _scatter(rng, rng.poisson(area / 200), (-hx + 1, -hy + 1), (hx - 1, hy - 1)):
            st.bin(*p, rng)
        for p in _scatter(rng, rng.poisson(area / 150), (-hx + 1, -hy + 1), (hx - 1, hy - 1)):
            st.bush(*p, rng)
        boxes, box_sem, cyl, cyl_sem, sph, sph_sem, keep = st.arrays()
        free = np.array([-hx, -hy, hx, hy])
        layout = Layout2D("campus", free, np.zeros((0, 3)), np.zeros(0, np.int64), np.zeros((0, 4)),
                          np.zeros(0, np.int64), keep)
        ego = simulate_robot(rng, layout, num_steps, dt, ego_moving_prob)
        n_walk = int(round(n_people * rng.uniform(0.5, 0.9)))
        n_groups = int(rng.integers(0, 3))
        crowd = simulate_crowd(rng, layout, num_steps, dt, num_walking=n_walk,
                               num_standing=max(n_people - n_walk - 3 * n_groups, 0), num_groups=n_groups,
                               robot_xy=ego[:, :2], slow_fraction=0.1)
        # A road along the far side with a few cars; cyclists cross the plaza.
        road_y = hy + 4.0
        n_cars = min(n_cars, 4)
        lane = rng.choice([-1.6, 1.6], n_cars)
        gaps = rng.uniform(8.0, 25.0, n_cars)
        x0 = -30 + np.where(lane < 0, np.cumsum(np.where(lane < 0, gaps, 0)), np.cumsum(np.where(lane > 0, gaps, 0)))
        car_xy0 = np.c_[x0, road_y + lane]
        car_yaw = np.where(lane > 0, np.pi, 0.0)
        # one speed per lane (0 = a queue of parked cars), so cars never drive through each other
        lane_speed = np.where(rng.random(2) < 0.5, 0.0, rng.uniform(3, 9, 2))
        car_speed = np.where(lane < 0, lane_speed[0], lane_speed[1])
        road_wrap = 80.0
        cyc_xy0 = np.c_[np.full(n_cyc, -hx + 1), rng.uniform(-hy + 1, hy - 1, n_cyc)]
        cyc_yaw = np.zeros(n_cyc)
        cyc_span = np.full(n_cyc, 2 * hx - 2)
        cyc_speed = rng.uniform(2.5, 5.5, n_cyc)
        cyc_xy0[:, 0] += rng.uniform(0, 1, n_cyc) * cyc_span  # start somewhere along the path
    elif kind == "street":
        # Cross-section from the centre line: a 3.5 m lane each way, a bike lane (1.5 m), a parking strip
        # (2.2 m), then the sidewalk.
        lane_half = 1.75
        bike = 1.5
        road_half = 2 * lane_half + bike + 2.2
        walk = rng.uniform(2.5, 5.0)
        length = 120.0
        facades = _buildings_around(rng, length / 2, road_half + walk)
        buildings = facades[np.abs(facades[:, 0]) < length / 2]  # long sides only: the road stays open
        for side in (-1, 1):
            xs = np.arange(-length / 2, length / 2, rng.uniform(8, 15)) + rng.uniform(0, 5)
            for x in xs:
                (st.tree if rng.random() < 0.6 else st.pole)(x, side * (road_half + 0.5), rng)
        boxes, box_sem, cyl, cyl_sem, sph, sph_sem, keep = st.arrays()
        tracks = []
        ego_y = -lane_half
        ego = np.zeros((num_steps, 3))
        v_ego = 0.0 if rng.random() >= ego_moving_prob else rng.uniform(2, 10)
        ego[:, 0] = -10 + v_ego * dt * np.arange(num_steps)
        ego[:, 1] = ego_y
        for side in (-1, 1):
            lo, hi = sorted([side * (road_half + 0.8), side * (road_half + walk)])
            lay = Layout2D("sidewalk", np.array([-40.0, lo, 40.0, hi]), np.zeros((0, 3)), np.zeros(0, np.int64),
                           np.zeros((0, 4)), np.zeros(0, np.int64), keep)
            k = n_people // 2 + (n_people % 2 if side > 0 else 0)
            n_walk = int(round(k * 0.8))
            tracks.append(simulate_crowd(rng, lay, num_steps, dt, num_walking=n_walk, num_standing=k - n_walk,
                                         num_groups=0, robot_xy=np.full((num_steps, 2), 1e3), slow_fraction=0.1))
        crowd = _concat_tracks(tracks)
        n_park = n_cars // 2
        n_move = n_cars - n_park
        # Parked cars along both curbs, at least a car length apart.
        side = rng.choice([-1, 1], n_park)
        gaps = rng.uniform(5.5, 15.0, n_park)
        x_right = -50 + np.cumsum(np.where(side < 0, gaps, 0.0))
        x_left = -50 + np.cumsum(np.where(side > 0, gaps, 0.0))
        park = np.c_[np.where(side < 0, x_right, x_left), side * (road_half - 1.1)]  # middle of the strip
        # Moving cars: oncoming lane at any speed; in the ego's lane they keep the ego's speed, spaced
        # ahead of and behind it, so nothing drives through the ego car.
        lanes = rng.choice([-1, 1], n_move) * lane_half
        own = lanes < 0
        spacing = np.cumsum(rng.uniform(8.0, 20.0, n_move)) * rng.choice([-1, 1])
        oncoming = -60 + np.cumsum(np.where(own, 0.0, rng.uniform(8.0, 25.0, n_move)))
        move = np.c_[np.where(own, -10 + spacing, oncoming), lanes]
        car_xy0 = np.concatenate([park, move])
        car_yaw = np.r_[np.where(rng.random(n_park) < 0.5, 0.0, np.pi), np.where(own, 0.0, np.pi)]
        car_speed = np.r_[np.zeros(n_park), np.where(own, v_ego, rng.uniform(3, 12))]  # one speed per lane
        road_wrap = length
        cyc_y = rng.choice([-1, 1], n_cyc) * (2 * lane_half + bike / 2)
        cyc_xy0 = np.c_[rng.uniform(-40, 0, n_cyc), cyc_y]
        cyc_yaw = np.where(cyc_y < 0, 0.0, np.pi)
        cyc_xy0[cyc_y > 0, 0] = rng.uniform(0, 40, int((cyc_y > 0).sum()))
        cyc_span = np.full(n_cyc, 40.0)
        cyc_speed = rng.uniform(3, 7, n_cyc)
    else:
        raise ValueError(f"unknown outdoor world kind {kind!r}; use 'campus' or 'street'")
    car_dims = np.c_[rng.uniform(3.9, 4.9, len(car_xy0)), rng.uniform(1.7, 1.95, len(car_xy0)),
                     rng.uniform(1.4, 1.75, len(car_xy0))]
    shapes = person_shapes(rng, crowd.num_persons)
    return OutdoorWorld(kind=kind, buildings=buildings, boxes=boxes, box_sem=box_sem, cylinders=cyl,
                        cylinder_sem=cyl_sem, spheres=sph, sphere_sem=sph_sem, car_xy0=car_xy0, car_yaw=car_yaw,
                        car_speed=car_speed, car_dims=car_dims, road_wrap=road_wrap, cyc_xy0=cyc_xy0,
                        cyc_yaw=cyc_yaw, cyc_speed=cyc_speed, cyc_span=cyc_span, crowd=crowd, shapes=shapes,
                        ego=ego, dt=dt)
