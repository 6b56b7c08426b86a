"""Tiny detector configs for tool tests: a CPU-sized CenterPoint on the real KITTI sample frames and the
demo DROW on synthetic scans, trained for one or two iterations by tools/train.py (seconds)."""
import importlib.util
import os

from lidar3d.config import Config

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
KITTI_RANGE = [0.0, -25.6, -3.0, 51.2, 25.6, 1.0]


def tool(name):
    """``main`` of ``tools/<name>.py``."""
    spec = importlib.util.spec_from_file_location(f"_tool_{name}", os.path.join(REPO, "tools", f"{name}.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.main


def kitti_dataset(data_root, split):
    """The real KITTI sample frames of ``split`` (000000 is in train, 000001 in val), range-filtered."""
    return dict(type="KittiDataset", data_root=str(data_root), split=split, missing="skip",
                pipeline=[dict(type="PointsRangeFilter", point_cloud_range=KITTI_RANGE)])


def tiny_centerpoint_kitti(data_root, work_dir):
    """CenterPoint with a narrow sparse encoder on 0.32 m voxels, KITTI classes, evaluated by KittiMetric."""
    classes = ["Car", "Pedestrian", "Cyclist"]
    return dict(
        model=dict(type="CenterPoint", class_names=classes,
                   backbone=dict(type="VoxelNet", in_channels=4, voxel_size=[0.32, 0.32, 0.25],
                                 point_cloud_range=KITTI_RANGE,
                                 middle_encoder=dict(type="SparseEncoder", base_channels=8, output_channels=16,
                                                     encoder_channels=((8,), (16, 16)),
                                                     encoder_paddings=((1,), (1, 1))),
                                 backbone=dict(type="SECOND", out_channels=(16, 32), layer_nums=(1, 1),
                                               layer_strides=(1, 2)),
                                 neck=dict(type="SECONDFPN", out_channels=(16, 16), upsample_strides=(1, 2))),
                   head=dict(type="CenterHead", tasks=None, with_velocity=False, code_weights=[1.0] * 8,
                             share_channels=16, head_channels=16,
                             test_cfg=dict(max_per_task=50, score_threshold=0.0, nms_type="circle",
                                           nms_radius=1.0, post_max_size=30))),
        train_dataloader=dict(batch_size=1, num_workers=0, shuffle=False, dataset=kitti_dataset(data_root, "train")),
        val_dataloader=dict(batch_size=1, num_workers=0, shuffle=False, dataset=kitti_dataset(data_root, "val")),
        val_evaluator=dict(type="KittiMetric", classes=classes, metrics=["bev", "3d"]),
        optimizer=dict(type="AdamW", lr=1e-3),
        scheduler=None,
        train_cfg=dict(by_epoch=False, max_iters=1, val_interval=1),
        default_hooks=dict(logger=dict(type="LoggerHook", interval=1, progress_bar=False),
                           checkpoint=dict(type="CheckpointHook", interval=1, save_best=None)),
        seed=0, work_dir=str(work_dir))


def train_tiny(cfg, tmp_path, name):
    """Dump ``cfg`` to ``tmp_path/<name>.py``, train it on the CPU; returns (config path, checkpoint path)."""
    path = str(tmp_path / f"{name}.py")
    (cfg if isinstance(cfg, Config) else Config(cfg)).dump(path)   # a Config keeps its variables legal
    tool("train")([path, "--device", "cpu"])
    return path, os.path.join(cfg["work_dir"], "latest.pth")
