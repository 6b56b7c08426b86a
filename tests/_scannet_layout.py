"""A small scene in ScanNet v2's raw release format, written by the tests (no real scene may be shipped).

The room is built in the axis-aligned frame (floor, one wall, a chair, a table, a lamp that is not a
benchmark class), then moved by the inverse of a known ``axisAlignment`` before writing, as the raw
scans are stored unaligned.
"""
import json
import os

import numpy as np

from lidar3d.datasets.io import write_ply_vertices

# (raw label, nyu40 id, box centre, box size) in the aligned frame
OBJECTS = [("floor", 2, (2.0, 2.0, 0.0), (4.0, 4.0, 0.02)),
           ("wall", 1, (0.0, 2.0, 1.25), (0.02, 4.0, 2.5)),
           ("chair", 5, (1.0, 1.0, 0.45), (0.5, 0.5, 0.9)),
           ("table", 7, (2.5, 2.5, 0.4), (1.2, 0.8, 0.8)),
           ("lamp", 35, (3.5, 0.5, 0.8), (0.3, 0.3, 0.4))]


def axis_alignment(angle=0.5, shift=(-1.0, 2.0, 0.1)):
    c, s = np.cos(angle), np.sin(angle)
    m = np.eye(4)
    m[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    m[:3, 3] = shift
    return m


def build_scene(scans_root, scene_id="scene0000_00", per_object=200, seed=0):
    rng = np.random.default_rng(seed)
    xyz, nyu, seg = [], [], []
    for k, (_, nyu40, centre, size) in enumerate(OBJECTS):
        pts = np.asarray(centre) + (rng.random((per_object, 3)) - 0.5) * np.asarray(size)
        pts[:2] = np.asarray(centre) - np.asarray(size) / 2      # put the extreme corners on the box
        pts[1] = np.asarray(centre) + np.asarray(size) / 2
        xyz.append(pts)
        nyu.append(np.full(per_object, nyu40))
        seg.append(100 * k + (np.arange(per_object) % 2) * 7)     # two segments per object
    aligned = np.concatenate(xyz)
    m = axis_alignment()
    inv = np.linalg.inv(m)
    raw = aligned @ inv[:3, :3].T + inv[:3, 3]
    n = len(raw)
    rgb = rng.integers(0, 256, (n, 3)).astype(np.uint8)
    folder = os.path.join(scans_root, scene_id)
    os.makedirs(folder, exist_ok=True)
    base = os.path.join(folder, scene_id)
    verts = dict(x=raw[:, 0].astype(np.float32), y=raw[:, 1].astype(np.float32), z=raw[:, 2].astype(np.float32),
                 red=rgb[:, 0], green=rgb[:, 1], blue=rgb[:, 2], alpha=np.full(n, 255, np.uint8))
    faces = np.arange(n - n % 3).reshape(-1, 3)
    write_ply_vertices(base + "_vh_clean_2.ply", verts, faces)
    write_ply_vertices(base + "_vh_clean_2.labels.ply", dict(verts, label=np.concatenate(nyu).astype(np.uint16)), faces)
    seg = np.concatenate(seg)
    json.dump(dict(params={}, sceneId=scene_id, segIndices=seg.tolist()), open(base + "_vh_clean_2.0.010000.segs.json", "w"))
    groups = [dict(id=k, objectId=k, segments=[100 * k, 100 * k + 7, 99999], label=name)
              for k, (name, *_rest) in enumerate(OBJECTS)]
    json.dump(dict(sceneId=scene_id, appId="fixture", segGroups=groups, segmentsFile=f"{scene_id}_vh_clean_2.0.010000.segs.json"),
              open(base + ".aggregation.json", "w"))
    with open(base + ".txt", "w") as f:
        f.write(f"axisAlignment = {' '.join(f'{v:.9f}' for v in m.reshape(-1))}\nsceneType = Office\n")
    return aligned, rgb
