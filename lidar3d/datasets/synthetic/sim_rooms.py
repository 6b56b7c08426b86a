"""SimRooms: furnished indoor rooms sampled as coloured surface points, ScanNet-like.

One sample is one room: floor, four walls (ceiling-less, as ScanNet reconstructions mostly are) with
doors, windows, pictures and curtains, and furniture built from boxes (:mod:`.room_furniture`) that
stands against the walls or in the room (tables with chairs around them). Points are drawn uniformly
on the visible surfaces (object bottoms, wall and floor behind or under furniture are not sampled),
jittered by 5 mm, and coloured per class and instance with per-point noise and a mild height shading.
Small unlabelled clutter on tables and desks gets the ignore label -1, as unannotated ScanNet points do.

Labels use the 20 ScanNet benchmark classes (``SEG_CLASSES``, ids 0-19 in ``pts_semantic_mask``); the
axis-aligned instance boxes ``gt_boxes [M, 7]`` (yaw 0) of the 18 object classes carry ``gt_labels``
indexed into ``DET_CLASSES`` (= ``CLASSES``; ScanNet's detection label space, no wall, no floor), with
the names and order of :mod:`lidar3d.datasets.scannet_classes`.

Sample: ``points [N, 6]`` float32 (x, y, z metres, r, g, b in [0, 1] times ``color_scale``),
``pts_semantic_mask [N]`` int64, ``pts_instance_mask [N]`` int64 (-1 = none), ``gt_boxes [M, 7]``
float32, ``gt_labels [M]`` int64, ``meta`` (room type, size, instance ids of the boxes, ...).
"""
from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from ...registry import DATASETS
from ..base import BaseDataset
from .lru import SampleCache
from .room_furniture import FURNITURE, chair
from .seeding import scene_rng, split_code
from .surface_sampling import box_faces, points_in_aabbs, sample_faces

SEG_CLASSES = ("wall", "floor", "cabinet", "bed", "chair", "sofa", "table", "door", "window", "bookshelf",
               "picture", "counter", "desk", "curtain", "refrigerator", "showercurtain", "toilet", "sink",
               "bathtub", "otherfurniture")
# ScanNet's 18 detection classes (seg classes 2..19), named as the ScanNet loader names them: the last
# one (NYU40 id 39) is called 'garbagebin' in that convention.
DET_CLASSES = SEG_CLASSES[2:-1] + ("garbagebin",)
_COLOR = {  # base RGB per class, in [0, 1]
    "wall": (0.82, 0.80, 0.74), "floor": (0.55, 0.42, 0.30), "cabinet": (0.58, 0.44, 0.30),
    "bed": (0.78, 0.74, 0.86), "chair": (0.30, 0.30, 0.36), "sofa": (0.38, 0.48, 0.60),
    "table": (0.64, 0.50, 0.36), "door": (0.68, 0.54, 0.40), "window": (0.70, 0.84, 0.94),
    "bookshelf": (0.48, 0.34, 0.24), "picture": (0.50, 0.40, 0.50), "counter": (0.74, 0.74, 0.72),
    "desk": (0.60, 0.50, 0.40), "curtain": (0.80, 0.70, 0.50), "refrigerator": (0.92, 0.92, 0.92),
    "showercurtain": (0.88, 0.90, 0.98), "toilet": (0.95, 0.95, 0.95), "sink": (0.90, 0.90, 0.92),
    "bathtub": (0.94, 0.94, 0.95), "otherfurniture": (0.50, 0.50, 0.45),
}
# room type -> size ranges (x, y), wall furniture (name, min, max), free furniture, doors, windows, pictures
ROOM_TYPES: Dict[str, Dict[str, Any]] = {
    "bedroom": dict(size=((3.0, 5.5), (3.0, 5.0)), wall=[("bed", 1, 1), ("nightstand", 0, 2), ("cabinet", 0, 2),
                    ("desk", 0, 1), ("bookshelf", 0, 1)], free=[("other", 0, 1)],
                    doors=(1, 1), windows=(1, 2), pictures=(0, 2)),
    "living_room": dict(size=((4.0, 8.0), (3.5, 6.5)), wall=[("sofa", 1, 2), ("bookshelf", 0, 2), ("cabinet", 0, 2)],
                        free=[("table", 0, 1), ("coffee_table", 0, 1), ("other", 0, 2), ("chair", 0, 2)],
                        doors=(1, 2), windows=(1, 3), pictures=(0, 3)),
    "office": dict(size=((3.5, 8.0), (3.0, 7.0)), wall=[("desk", 1, 4), ("cabinet", 1, 3), ("bookshelf", 0, 2)],
                   free=[("table", 0, 1), ("chair", 0, 2), ("other", 0, 1)], doors=(1, 2), windows=(1, 2),
                   pictures=(0, 1)),
    "kitchen": dict(size=((3.0, 6.0), (3.0, 5.0)), wall=[("counter", 1, 2), ("refrigerator", 1, 1), ("sink", 0, 1),
                    ("cabinet", 0, 2)], free=[("table", 0, 1)], doors=(1, 1), windows=(0, 2), pictures=(0, 1)),
    "bathroom": dict(size=((2.0, 3.5), (2.0, 3.5)), wall=[("toilet", 1, 1), ("sink", 1, 1), ("bathtub", 0, 1),
                     ("cabinet", 0, 1)], free=[], doors=(1, 1), windows=(0, 1), pictures=(0, 1)),
}
# wall i: (normal pointing into the room, quarter turns that put an object's +y back against it)
_WALLS = ((np.array([0.0, 1.0]), 2), (np.array([-1.0, 0.0]), 3), (np.array([0.0, -1.0]), 0), (np.array([1.0, 0.0]), 1))


def _rotate_parts(parts: np.ndarray, quarter_turns: int) -> np.ndarray:
    """Rotate object parts [K, 6] about z by ``quarter_turns`` x 90 degrees (CCW)."""
    out = parts.copy()
    for _ in range(quarter_turns % 4):
        out[:, [0, 1]] = np.stack([-out[:, 1], out[:, 0]], 1)
        out[:, [3, 4]] = out[:, [4, 3]]
    return out


def _aabb(parts: np.ndarray) -> np.ndarray:
    lo = (parts[:, :3] - parts[:, 3:] / 2).min(0)
    hi = (parts[:, :3] + parts[:, 3:] / 2).max(0)
    return np.r_[(lo + hi) / 2, hi - lo]


class _Room:
    """Accumulates instances (parts, class) while a room is furnished."""

    def __init__(self, rng, size, height):
        self.rng, self.size, self.height = rng, size, height
        self.parts: List[np.ndarray] = []      # per instance: [K, 6] world parts
        self.classes: List[str] = []
        self.footprints: List[np.ndarray] = []  # (cx, cy, sx, sy) of floor-standing instances
        self.wall_used = {i: [] for i in range(4)}  # intervals along each wall taken at floor level
        self.wall_high = {i: [] for i in range(4)}  # intervals taken at eye level (windows, pictures)
        self.holes: List[np.ndarray] = []       # door and window openings cut out of the walls
        self.clutter: List[np.ndarray] = []

    def add(self, parts, cls, footprint=True):
        self.parts.append(parts)
        self.classes.append(cls)
        if footprint:
            a = _aabb(parts)
            self.footprints.append(np.r_[a[0], a[1], a[3], a[4]])

    def overlaps(self, fp, margin=0.15):
        if not self.footprints:
            return False
        f = np.array(self.footprints)
        return bool(np.any((np.abs(f[:, 0] - fp[0]) < (f[:, 2] + fp[2]) / 2 + margin)
                           & (np.abs(f[:, 1] - fp[1]) < (f[:, 3] + fp[3]) / 2 + margin)))

    def wall_geometry(self, wall):
        """(start point, unit direction, length) of wall ``wall`` along its interior face."""
        hx, hy = self.size / 2
        starts = [np.array([-hx, -hy]), np.array([hx, -hy]), np.array([hx, hy]), np.array([-hx, hy])]
        dirs = [np.array([1.0, 0]), np.array([0, 1.0]), np.array([-1.0, 0]), np.array([0, -1.0])]
        length = self.size[0] if wall % 2 == 0 else self.size[1]
        return starts[wall], dirs[wall], length

    def free_interval(self, wall, width, used, tries=20):
        _, _, length = self.wall_geometry(wall)
        if width > length - 0.2:
            return None
        for _ in range(tries):
            t = self.rng.uniform(0.1 + width / 2, length - 0.1 - width / 2)
            if all(t + width / 2 + 0.05 < a or t - width / 2 - 0.05 > b for a, b in used):
                return t
        return None

    def place_on_wall(self, parts_local, cls, tall=False):
        """Put an object with its +y back against a random wall; False when no space is left."""
        for wall in self.rng.permutation(4):
            normal, turns = _WALLS[wall]
            parts = _rotate_parts(parts_local, turns)
            a = _aabb(parts)
            width = a[3] if wall % 2 == 0 else a[4]
            depth = a[4] if wall % 2 == 0 else a[3]
            t = self.free_interval(wall, width, self.wall_used[wall] + (self.wall_high[wall] if tall else []))
            if t is None:
                continue
            start, direction, _ = self.wall_geometry(wall)
            centre = start + direction * t + normal * (depth / 2 + 0.01)
            parts = parts.copy()
            parts[:, :2] += centre - a[:2]
            fp = np.r_[centre, (a[3], a[4])]
            if self.overlaps(fp, margin=0.05):
                continue
            self.wall_used[wall].append((t - width / 2, t + width / 2))
            if tall:
                self.wall_high[wall].append((t - width / 2, t + width / 2))
            self.add(parts, cls)
            return parts
        return None

    def place_free(self, parts_local, cls, tries=25):
        hx, hy = self.size / 2
        for _ in range(tries):
            parts = _rotate_parts(parts_local, int(self.rng.integers(4)))
            a = _aabb(parts)
            if a[3] > 2 * hx - 1.0 or a[4] > 2 * hy - 1.0:
                return None
            c = np.array([self.rng.uniform(-hx + 0.5 + a[3] / 2, hx - 0.5 - a[3] / 2),
                          self.rng.uniform(-hy + 0.5 + a[4] / 2, hy - 0.5 - a[4] / 2)])
            fp = np.r_[c, a[3], a[4]]
            if self.overlaps(fp, margin=0.5):
                continue
            parts = parts.copy()
            parts[:, :2] += c - a[:2]
            self.add(parts, cls)
            return parts
        return None

    def wall_panel(self, wall, width, z0, height, thickness, offset, cls, high=True, cut=False):
        """A thin box on a wall (door, window, picture, curtain); ``cut`` removes the wall behind it."""
        used = self.wall_used[wall] + self.wall_high[wall] if high else self.wall_used[wall]
        t = self.free_interval(wall, width, used)
        if t is None:
            return None
        normal, _ = _WALLS[wall]
        start, direction, _ = self.wall_geometry(wall)
        centre = start + direction * t + normal * offset
        sx, sy = (width, thickness) if wall % 2 == 0 else (thickness, width)
        part = np.array([[centre[0], centre[1], z0 + height / 2, sx, sy, height]])
        self.add(part, cls, footprint=False)
        (self.wall_high if high else self.wall_used)[wall].append((t - width / 2, t + width / 2))
        if cls == "door":
            self.wall_high[wall].append((t - width / 2, t + width / 2))
        if cut:
            hole = part[0].copy()
            hole[3 if wall % 2 else 4] = 0.4
            hole[3 if wall % 2 == 0 else 4] = width
            self.holes.append(hole)
        return t


def build_room(rng: np.random.Generator, room_type: Optional[str] = None) -> _Room:
    """Sample the geometry of one furnished room (see module docstring)."""
    room_type = room_type or str(rng.choice(list(ROOM_TYPES)))
    if room_type not in ROOM_TYPES:
        raise ValueError(f"unknown room type {room_type!r}; known: {sorted(ROOM_TYPES)}")
    spec = ROOM_TYPES[room_type]
    size = np.array([rng.uniform(*spec["size"][0]), rng.uniform(*spec["size"][1])])
    room = _Room(rng, size, rng.uniform(2.4, 3.1))
    room.room_type = room_type
    for _ in range(rng.integers(spec["doors"][0], spec["doors"][1] + 1)):
        room.wall_panel(int(rng.integers(4)), rng.uniform(0.8, 1.0), 0.0, rng.uniform(2.0, 2.1), 0.05, -0.03,
                        "door", high=False, cut=True)
    for _ in range(rng.integers(spec["windows"][0], spec["windows"][1] + 1)):
        wall = int(rng.integers(4))
        w, sill = rng.uniform(0.8, 2.0), rng.uniform(0.8, 1.0)
        t = room.wall_panel(wall, w, sill, rng.uniform(1.0, 1.4), 0.05, -0.02, "window", cut=True)
        if t is not None and rng.random() < 0.6:  # curtains on both sides of the window
            normal, _ = _WALLS[wall]
            start, direction, _ = room.wall_geometry(wall)
            cw = rng.uniform(0.25, 0.5)
            for side in (-1, 1):
                c = start + direction * (t + side * (w / 2 + cw / 2)) + normal * 0.08
                sx, sy = (cw, 0.06) if wall % 2 == 0 else (0.06, cw)
                room.add(np.array([[c[0], c[1], 1.15, sx, sy, 2.1]]), "curtain", footprint=False)
    for name, lo, hi in spec["wall"]:
        builder, cls, _ = FURNITURE[name]
        for _ in range(rng.integers(lo, hi + 1)):
            local = builder(rng)
            parts = room.place_on_wall(local, cls, tall=_aabb(local)[5] > 1.0)
            if parts is None:
                continue
            if name == "desk":
                _chairs_at(room, parts, 1, front_only=True)
            if name == "bathtub" and rng.random() < 0.7:  # shower curtain along the open long side
                a = _aabb(parts)
                long_x = a[3] >= a[4]
                into = -_WALLS[_wall_of(room, a)][0]
                off = (a[:2] - into * (a[4] if long_x else a[3]) / 2)
                sx, sy = (a[3], 0.03) if long_x else (0.03, a[4])
                room.add(np.array([[off[0], off[1], 1.25, sx, sy, 1.5]]), "showercurtain", footprint=False)
            if name in ("desk", "counter", "cabinet", "nightstand"):
                _clutter_on(room, parts)
    for name, lo, hi in spec["free"]:
        builder, cls, _ = FURNITURE[name]
        for _ in range(rng.integers(lo, hi + 1)):
            parts = room.place_free(builder(rng), cls)
            if parts is not None and name == "table":
                _chairs_at(room, parts, int(rng.integers(2, 7)))
                _clutter_on(room, parts)
    for _ in range(rng.integers(spec["pictures"][0], spec["pictures"][1] + 1)):
        h = rng.uniform(0.3, 0.9)
        room.wall_panel(int(rng.integers(4)), rng.uniform(0.3, 1.2), rng.uniform(1.3, 1.8) - h / 2, h, 0.03,
                        0.02, "picture")
    return room


def _wall_of(room: _Room, aabb: np.ndarray) -> int:
    hx, hy = room.size / 2
    gaps = [aabb[1] - aabb[4] / 2 + hy, hx - aabb[0] - aabb[3] / 2, hy - aabb[1] - aabb[4] / 2,
            aabb[0] - aabb[3] / 2 + hx]
    return int(np.argmin(gaps))


def _chairs_at(room: _Room, table_parts: np.ndarray, n: int, front_only: bool = False):
    """Chairs around a table (or in front of a desk), facing it."""
    rng = room.rng
    a = _aabb(table_parts)
    hx, hy = room.size / 2
    sides = [(0, -1), (0, 1), (-1, 0), (1, 0)]
    if front_only:
        sides = [tuple(_WALLS[_wall_of(room, a)][0].astype(int))]
    for k in range(n):
        sx_, sy_ = sides[k % len(sides)] if front_only else sides[rng.integers(4)]
        # chair back (+y local) points away from the table: turns so +y maps onto (sx_, sy_)
        turns = {(0, 1): 0, (-1, 0): 1, (0, -1): 2, (1, 0): 3}[(sx_, sy_)]
        parts = _rotate_parts(chair(rng), turns)
        c = _aabb(parts)
        along = rng.uniform(-0.3, 0.3) * (a[3] if sx_ == 0 else a[4])
        pos = a[:2] + np.array([sx_ * (a[3] / 2 + c[3] / 2 - 0.05) + (along if sx_ == 0 else 0),
                                sy_ * (a[4] / 2 + c[4] / 2 - 0.05) + (along if sy_ == 0 else 0)])
        if np.any(np.abs(pos) + c[3:5] / 2 > np.array([hx, hy]) - 0.02):
            continue
        parts[:, :2] += pos - c[:2]
        room.add(parts, "chair", footprint=False)


def _clutter_on(room: _Room, parts: np.ndarray):
    """Small unlabelled objects (books, cups, monitors) on a top surface: semantic label -1."""
    rng = room.rng
    a = _aabb(parts)
    top = a[2] + a[5] / 2
    for _ in range(rng.poisson(1.5)):
        s = rng.uniform(0.08, 0.35, 3) * np.array([1, 1, 1.2])
        s[:2] = np.minimum(s[:2], a[3:5] * 0.8)
        c = a[:2] + (rng.random(2) - 0.5) * (a[3:5] - s[:2])
        room.clutter.append(np.r_[c, top + s[2] / 2, s])


def sample_room_points(rng: np.random.Generator, room: _Room, num_points: int, noise: float = 0.005):
    """Surface points of a furnished room: xyz [N, 3], rgb [N, 3], semantic [N], instance [N]."""
    hx, hy = room.size / 2
    H = room.height
    # Structure: floor (instance 0) and four walls (instances 1-4), as faces.
    s_origin = [np.array([-hx, -hy, 0.0])]
    s_u, s_v = [np.array([2 * hx, 0, 0])], [np.array([0, 2 * hy, 0])]
    for w in range(4):
        start, direction, length = room.wall_geometry(w)
        s_origin.append(np.r_[start, 0.0])
        s_u.append(np.r_[direction * length, 0.0])
        s_v.append(np.array([0, 0, H]))
    s_origin, s_u, s_v = np.array(s_origin), np.array(s_u), np.array(s_v)
    s_cls = np.array([SEG_CLASSES.index("floor")] + [SEG_CLASSES.index("wall")] * 4)

    parts = np.concatenate(room.parts) if room.parts else np.zeros((0, 6))
    part_inst = np.repeat(np.arange(len(room.parts)), [len(p) for p in room.parts]) + 5
    part_cls = np.repeat([SEG_CLASSES.index(c) for c in room.classes], [len(p) for p in room.parts])
    clutter = np.array(room.clutter).reshape(-1, 6)
    all_boxes = np.concatenate([parts, clutter])
    o, u, v, owner = box_faces(all_boxes)
    f_origin = np.concatenate([s_origin, o])
    f_u, f_v = np.concatenate([s_u, u]), np.concatenate([s_v, v])
    f_cls = np.concatenate([s_cls, np.r_[part_cls, np.full(len(clutter), -1)][owner]]).astype(np.int64)
    f_inst = np.concatenate([np.arange(5), np.r_[part_inst, np.full(len(clutter), -1)][owner]]).astype(np.int64)

    area = np.linalg.norm(np.cross(f_u, f_v), axis=1).sum()
    density = 1.3 * num_points / max(area, 1e-6)
    pts, face = sample_faces(rng, f_origin, f_u, f_v, density)
    sem, inst = f_cls[face], f_inst[face]

    # Hide what a scanner cannot see: walls behind openings, wall/floor behind or under furniture.
    # Each structural face is tested only against the boxes that touch it (a handful).
    hide = np.zeros(len(pts), bool)
    solid = all_boxes[all_boxes[:, 5] > 0.1]  # thin tops do not hide the floor far below them
    lo, hi = solid[:, :3] - solid[:, 3:] / 2, solid[:, :3] + solid[:, 3:] / 2
    holes = np.array(room.holes).reshape(-1, 6)
    for face in range(5):
        idx = np.nonzero(inst == face)[0]
        if face == 0:
            near = solid[lo[:, 2] < 0.03]
        else:
            normal, _ = _WALLS[face - 1]
            axis = 1 if normal[1] != 0 else 0
            plane = -normal[axis] * (hy if axis == 1 else hx)
            gap = np.minimum(np.abs(lo[:, axis] - plane), np.abs(hi[:, axis] - plane))
            near = np.concatenate([solid[gap < 0.05], holes])
        if len(idx) and len(near):
            hide[idx] = points_in_aabbs(pts[idx], near, margin=0.015).any(1)
    keep = np.nonzero(~hide)[0]
    if len(keep) > num_points:
        keep = np.sort(rng.choice(keep, num_points, replace=False))
    pts, sem, inst = pts[keep], sem[keep], inst[keep]
    pts = pts + rng.normal(0.0, noise, pts.shape)

    # Colours: class base, per-instance tint, per-point noise, darker towards the floor.
    n_inst = 5 + len(room.parts)
    tint = rng.normal(0.0, 0.07, (n_inst + 1, 3))
    base = np.array([_COLOR[c] for c in SEG_CLASSES] + [(0.5, 0.5, 0.5)])
    rgb = base[np.where(sem >= 0, sem, len(SEG_CLASSES))]
    pic = sem == SEG_CLASSES.index("picture")
    rgb[pic] = rng.random((pic.sum(), 3))  # pictures are colourful
    clutter_col = rng.random((max(len(clutter), 1), 3))
    rgb[sem < 0] = clutter_col[rng.integers(0, len(clutter_col), (sem < 0).sum())]
    rgb = rgb + tint[np.where(inst >= 0, inst, n_inst)] + rng.normal(0.0, 0.03, rgb.shape)
    rgb *= (0.85 + 0.15 * np.clip(pts[:, 2:3] / H, 0, 1))
    return pts, np.clip(rgb, 0.0, 1.0), sem, inst


@DATASETS.register()
class SimRooms(BaseDataset):
    """Seeded furnished rooms (see module docstring).

    Args:
        split: 'train' | 'val' | 'test' (disjoint scene seeds); num_samples: number of rooms.
        num_points: points per room (fewer only if the surfaces are tiny); room_types: subset of
            ``ROOM_TYPES`` (default all); color_scale: multiply colours (255 for uint8-like values);
            min_box_points: boxes of instances with fewer sampled points are dropped;
            cache_samples: keep every generated room in memory (returned as copies).
    """

    CLASSES = DET_CLASSES          # label space of gt_labels, as in the ScanNet loader
    SEG_CLASSES = SEG_CLASSES      # label space of pts_semantic_mask
    DET_CLASSES = DET_CLASSES

    def __init__(self, split: str = "train", num_samples: int = 200, seed: int = 0, num_points: int = 40000,
                 room_types: Optional[Sequence[str]] = None, color_scale: float = 1.0, noise: float = 0.005,
                 min_box_points: int = 5, cache_samples: bool = False, pipeline=None, test_mode: bool = False):
        super().__init__(pipeline=pipeline, test_mode=test_mode)
        self._sample_cache = SampleCache(cache_samples)
        split_code(split)
        if num_samples < 1 or num_points < 100:
            raise ValueError(f"SimRooms: need num_samples >= 1 and num_points >= 100, got {num_samples}, {num_points}")
        for r in room_types or ():
            if r not in ROOM_TYPES:
                raise ValueError(f"SimRooms: unknown room type {r!r}; known: {sorted(ROOM_TYPES)}")
        self.split, self.num_samples, self.seed = split, int(num_samples), int(seed)
        self.num_points, self.room_types = int(num_points), tuple(room_types) if room_types else None
        self.color_scale, self.noise, self.min_box_points = float(color_scale), float(noise), int(min_box_points)

    @property
    def metainfo(self) -> Dict[str, Any]:
        return dict(super().metainfo, seg_classes=SEG_CLASSES, det_classes=DET_CLASSES)

    def __len__(self) -> int:
        return self.num_samples

    def get_sample(self, index: int) -> Dict[str, Any]:
        return self._sample_cache.get(int(index), lambda: self._generate(int(index)))

    def _generate(self, index: int) -> Dict[str, Any]:
        if not 0 <= index < self.num_samples:
            raise IndexError(f"SimRooms index {index} out of range [0, {self.num_samples})")
        rng = scene_rng(self.seed, self.split, index)
        kind = str(rng.choice(self.room_types)) if self.room_types else None
        room = build_room(rng, kind)
        xyz, rgb, sem, inst = sample_room_points(rng, room, self.num_points, self.noise)
        counts = np.bincount(inst[inst >= 0], minlength=5 + len(room.parts))
        boxes, labels, box_inst = [], [], []
        for i, (parts, cls) in enumerate(zip(room.parts, room.classes)):  # per instance, a few dozen
            if counts[5 + i] >= self.min_box_points:
                a = _aabb(parts)
                boxes.append(np.r_[a, 0.0])
                labels.append(SEG_CLASSES.index(cls) - 2)  # detection index = seg index - 2
                box_inst.append(5 + i)
        points = np.concatenate([xyz, rgb * self.color_scale], axis=1).astype(np.float32)
        meta = dict(dataset="SimRooms", split=self.split, scene_id=f"sim_{self.split}_{index:05d}", frame_id=index,
                    room_type=room.room_type, room_size=np.r_[room.size, room.height].astype(np.float32),
                    box_instance_ids=np.array(box_inst, dtype=np.int64), seg_classes=SEG_CLASSES, det_classes=DET_CLASSES)
        return dict(points=points, pts_semantic_mask=sem.astype(np.int64), pts_instance_mask=inst.astype(np.int64),
                    gt_boxes=np.array(boxes, dtype=np.float32).reshape(-1, 7),
                    gt_labels=np.array(labels, dtype=np.int64), meta=meta)
