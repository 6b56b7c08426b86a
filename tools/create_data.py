#!/usr/bin/env python
"""Build the index files that make loading fast at train time (JSON / numpy only, never pickles).

    python tools/create_data.py kitti    --root data/kitti                   [--out DIR]
    python tools/create_data.py nuscenes --root data/nuscenes --version v1.0-trainval
    python tools/create_data.py scannet  --root data/scannet                 [--out data/scannet]
    python tools/create_data.py jrdb     --root data/jrdb                    [--subset train_dataset]
    python tools/create_data.py drow     --root data/DROWv2-data

kitti:    kitti_infos_{train,val,trainval,test}.json (calib, labels, image size per frame) and the
          GT database for ObjectSample (kitti_gt_database/*.bin + kitti_dbinfos_train.json).
nuscenes: nuscenes_infos_{train,val}.json (or mini_/test) with poses, sweep transforms and LiDAR-frame
          boxes, so training never loads the relational tables; plus the GT database.
scannet:  the preprocessed layout (points/, semantic_mask/, instance_mask/ *.bin) from scans/, and
          scannet_infos_{train,val,test}.json (axis alignment, object classes, boxes).
jrdb:     timestamps/<seq>/frames_pc_im_laser.json (nearest laser scan / camera frame per cloud).
drow:     <recording>.bag.csv.npz next to each csv (parsed scans).
Frames listed in a split but absent on disk are skipped with a message.
"""
import argparse
import glob
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from lidar3d.utils.progress import track  # noqa: E402
from lidar3d.utils import strict_json  # noqa: E402


def _dump(obj, path):
    with open(path, "w") as f:
        strict_json.dump(obj, f)
    print(f"wrote {path}")


def _lists(d):
    import numpy as np

    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in d.items()}


def create_kitti(root, out, classes=("Car", "Pedestrian", "Cyclist")):
    from lidar3d.datasets.kitti_dataset import KittiDataset
    from lidar3d.datasets.transforms.gt_database import create_gt_database

    keep = ("P0", "P1", "P2", "P3", "R0_rect", "Tr_velo_to_cam", "Tr_imu_to_velo")
    for split in ("train", "val", "trainval", "test"):
        if not all(os.path.isfile(os.path.join(root, "ImageSets", f"{s}.txt"))
                   for s in (["train", "val"] if split == "trainval" else [split])):
            continue
        ds = KittiDataset(root, split=split, missing="skip", classes=classes)
        frames = []
        for i, fid in enumerate(track(ds.frame_ids, f"kitti {split} infos")):
            calib, annos, shape = ds.load_annos(i)
            info = dict(frame_id=fid, image_shape=list(shape) if shape else None,
                        calib={k: v.tolist() for k, v in calib.items() if k in keep})
            if annos is not None:
                info["annos"] = _lists({k: v for k, v in annos.items() if k != "score"})
            frames.append(info)
        _dump(dict(split=split, frames=frames), os.path.join(out, f"kitti_infos_{split}.json"))
        if split == "train":
            print(f"wrote {create_gt_database(ds, out, 'kitti')}")


def create_nuscenes(root, out, version):
    from lidar3d.datasets.nuscenes_dataset import NuScenesDataset
    from lidar3d.datasets.transforms.gt_database import create_gt_database

    splits = {"v1.0-mini": ("mini_train", "mini_val"), "v1.0-test": ("test",)}.get(version, ("train", "val"))
    for split in splits:
        ds = NuScenesDataset(root, version=version, split=split, load_sweeps=10)
        infos = [ds.build_info(i) for i in track(range(len(ds)), f"nuscenes {split} infos")]
        path = os.path.join(out, f"nuscenes_infos_{split}.json")
        _dump(dict(version=version, split=split, infos=infos), path)
        if split in ("train", "mini_train"):
            print(f"wrote {create_gt_database(NuScenesDataset(root, version=version, ann_file=path, load_sweeps=0), out, 'nuscenes')}")


def create_scannet(root, out):
    from lidar3d.datasets.scannet_dataset import read_scene_list
    from lidar3d.datasets.scannet_scene import read_raw_scene, write_preprocessed_scene

    os.makedirs(os.path.join(out, "meta_data"), exist_ok=True)
    for split in ("train", "val", "test"):
        lst = os.path.join(root, "meta_data", f"scannetv2_{split}.txt")
        if not os.path.isfile(lst):
            continue
        scenes = [s for s in read_scene_list(lst) if os.path.isdir(os.path.join(root, "scans", s))]
        print(f"{split}: {len(scenes)} scenes on disk")
        entries = [write_preprocessed_scene(read_raw_scene(os.path.join(root, "scans", s), s), out, s)
                   for s in track(scenes, f"scannet {split} scenes")]
        if os.path.abspath(out) != os.path.abspath(root):
            with open(os.path.join(out, "meta_data", f"scannetv2_{split}.txt"), "w") as f:
                f.write("\n".join(scenes) + "\n")
        _dump(dict(split=split, scenes=entries), os.path.join(out, f"scannet_infos_{split}.json"))


def create_jrdb(root, subset):
    from lidar3d.datasets.jrdb_dataset import write_frame_association

    base = os.path.join(root, subset)
    for ts in sorted(glob.glob(os.path.join(base, "timestamps", "*", "frames_pc.json"))):
        seq = os.path.basename(os.path.dirname(ts))
        if os.path.isfile(os.path.join(base, "lasers", seq, "timestamps.txt")):
            print(f"wrote {write_frame_association(base, seq)}")
        else:
            print(f"{seq}: no lasers/{seq}/timestamps.txt, skipped")


def create_drow(root):
    from lidar3d.datasets.drow_dataset import write_scan_cache

    for csv in sorted(glob.glob(os.path.join(root, "*", "*.csv"))):
        print(f"wrote {write_scan_cache(csv[:-len('.csv')])}")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("dataset", choices=["kitti", "nuscenes", "scannet", "jrdb", "drow"])
    p.add_argument("--root", required=True, help="dataset folder, laid out as the provider ships it")
    p.add_argument("--out", help="where index files go (default: --root)")
    p.add_argument("--version", default="v1.0-trainval", help="nuScenes table folder (v1.0-trainval/mini/test)")
    p.add_argument("--subset", default="train_dataset", help="JRDB root folder (train_dataset / test_dataset)")
    args = p.parse_args(argv)
    out = args.out or args.root
    os.makedirs(out, exist_ok=True)
    if args.dataset == "kitti":
        create_kitti(args.root, out)
    elif args.dataset == "nuscenes":
        create_nuscenes(args.root, out, args.version)
    elif args.dataset == "scannet":
        create_scannet(args.root, out)
    elif args.dataset == "jrdb":
        create_jrdb(args.root, args.subset)
    else:
        create_drow(args.root)


if __name__ == "__main__":
    main()
