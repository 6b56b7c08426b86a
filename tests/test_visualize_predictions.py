"""tools/visualize.py with predictions: the metric's matching decides the colours, and PNGs are drawn for
the real KITTI and JRDB frames from a --dump folder and from a checkpoint."""
import os

import numpy as np
import pytest

from _tiny_detectors import REPO, tiny_centerpoint_kitti, tool, train_tiny
from lidar3d.evaluation.box_result_writer import write_box_results
from lidar3d.evaluation.laser2d_result_writer import write_laser2d_results
from lidar3d.evaluation.prediction_dump import laser_frame
from lidar3d.evaluation.prediction_matching import MatchRule, match_boxes, match_centers, matching_rule
from lidar3d.visualization.match_style import FP, MATCHED_GT, MISSED, TP, UNLABELLED, detection_colors, gt_colors

JRDB_SEQ = "bytes-cafe-2019-02-07_0"


def _box(x, y, dx=4.0, dy=2.0):
    return [x, y, 0.0, dx, dy, 1.5, 0.0]


def test_box_colouring_follows_each_metrics_matching():
    gt = np.array([_box(0, 0), _box(10, 0), _box(30, 0)])
    det = np.array([_box(0.4, 0),      # on GT 0, IoU 0.82, best score
                    _box(0.05, 0),     # on GT 0 too, IoU 0.98, lower score
                    _box(20, 0),       # nowhere
                    _box(10, 0),       # on GT 1 but below the score threshold
                    _box(31.2, 0)])    # on GT 2 with IoU 0.54
    scores = np.array([0.9, 0.6, 0.8, 0.1, 0.7])
    labels = np.zeros(5, np.int64)
    voc = match_boxes(MatchRule("box_ap", 0.5, "bev"), det, scores, labels, gt, np.zeros(3, np.int64), score_thr=0.3)
    assert voc["keep"].tolist() == [True, True, True, False, True]
    assert voc["tp"].tolist() == [True, False, False, False, True]      # VOC: the higher score claims GT 0
    assert voc["gt_matched"].tolist() == [True, False, True]              # GT 1's only detection is below 0.3
    kitti = match_boxes(MatchRule("kitti"), det, scores, labels, gt, np.zeros(3, np.int64), ["Car"], score_thr=0.3)
    # devkit: GT 0 takes its best-overlapping detection; a Car needs IoU > 0.7
    assert kitti["tp"].tolist() == [False, True, False, False, False]
    assert kitti["gt_matched"].tolist() == [True, False, False]
    ped = match_boxes(MatchRule("kitti"), det, scores, labels, gt, np.zeros(3, np.int64), ["Pedestrian"], score_thr=0.3)
    assert ped["tp"].tolist() == [False, True, False, False, True]       # 0.54 > 0.5 for pedestrians
    other_class = match_boxes(MatchRule("box_ap", 0.5, "bev"), det, scores, np.ones(5, np.int64), gt,
                              np.zeros(3, np.int64), score_thr=0.3)
    assert not other_class["tp"].any() and not other_class["gt_matched"].any()
    centre = match_boxes(MatchRule("nuscenes", None, "centroid"), det, scores, labels, gt, np.zeros(3, np.int64),
                         score_thr=0.3)
    assert centre["tp"].tolist() == [True, False, False, False, True]    # 0.4 m and 1.2 m are within 2 m
    assert detection_colors(voc, True) == [TP, FP, FP, FP, TP] and gt_colors(voc) == [MATCHED_GT, MISSED, MATCHED_GT]
    assert detection_colors(voc, False) == [UNLABELLED] * 5


def test_centre_colouring_uses_the_maximum_matching_of_the_reference():
    gt = np.array([[0.0, 0.0], [0.8, 0.0], [5.0, 5.0]])
    det = np.array([[0.45, 0.0], [1.2, 0.0], [9.0, 9.0], [5.0, 5.1]])
    status = match_centers(det, [0.9, 0.8, 0.7, 0.2], gt, radius=0.5, score_thr=0.3)
    # greedy-nearest would give detection 0 to GT 1 and leave detection 1 without a partner
    assert status["tp"].tolist() == [True, True, False, False]
    assert status["keep"].tolist() == [True, True, True, False]
    assert status["gt_matched"].tolist() == [True, True, False]


def test_matching_rule_is_read_from_the_evaluator():
    assert matching_rule(dict(type="KittiMetric")).kind == "kitti"
    assert matching_rule(dict(type="KittiMetric")).class_threshold("Pedestrian") == 0.5
    r = matching_rule([dict(type="BoxAP", class_names=["p"], iou_thresholds=[0.3, 0.5], iou_type="bev")])
    assert (r.kind, r.threshold, r.iou_type, r.describe()) == ("box_ap", 0.3, "bev", "BEV IoU >= 0.3")
    assert matching_rule(dict(type="ScanNetDetMetric")).describe() == "axis-aligned 3D IoU > 0.25"
    assert matching_rule(dict(type="JRDBMetric")).describe() == "3D IoU > 0.3"
    assert matching_rule(dict(type="DistanceAP", radii=[0.3, 0.5])).describe() == "centre < 0.5 m"
    assert matching_rule(dict(type="DistanceAP"), threshold=0.3).threshold == 0.3
    with pytest.raises(KeyError, match="no matching rule"):
        matching_rule(dict(type="SegMetric"))


def _pngs(folder):
    names = sorted(os.listdir(folder))
    assert all(os.path.getsize(os.path.join(folder, n)) > 10000 for n in names)
    return names


def test_kitti_real_frame_from_a_dump_and_from_the_checkpoint(shared_data, tmp_path):
    from lidar3d.registry import DATASETS, build
    from lidar3d.visualization.sample_camera import sample_camera

    cfg_path, ckpt = train_tiny(tiny_centerpoint_kitti(shared_data / "kitti", tmp_path / "work"), tmp_path, "kitti")
    tool("test")([cfg_path, ckpt, "--device", "cpu", "--dump", str(tmp_path / "dump")])
    vis = tool("visualize")
    vis([cfg_path, "--dump", str(tmp_path / "dump"), "--score-thr", "0.05", "--out", str(tmp_path / "from_dump")])
    assert _pngs(tmp_path / "from_dump") == ["kitti_0_pred_bev.png", "kitti_0_pred_camera.png"]
    vis([cfg_path, "--checkpoint", ckpt, "--out", str(tmp_path / "from_ckpt")])
    assert _pngs(tmp_path / "from_ckpt") == ["kitti_0_pred_bev.png", "kitti_0_pred_camera.png"]
    ds = build(tiny_centerpoint_kitti(shared_data / "kitti", tmp_path)["val_dataloader"]["dataset"], DATASETS)
    camera = sample_camera(ds[0])
    assert camera.kind == "kitti" and camera.image_path.endswith(os.path.join("image_2", "000001.png"))
    with pytest.raises(FileNotFoundError, match="no dumped prediction"):
        vis([cfg_path, "--dump", str(tmp_path / "empty"), "--out", str(tmp_path / "none")])


def test_jrdb_real_frame_from_a_dump(shared_data, tmp_path):
    boxes = np.array([[2.0, -0.7, -0.2, 0.6, 0.6, 1.7, 0.0], [-3.0, -1.2, -0.2, 0.6, 0.6, 1.7, 0.5]])
    write_box_results(str(tmp_path / "dump" / "boxes" / JRDB_SEQ / "000000.json"), boxes, [0.8, 0.4], [0, 0],
                      ["pedestrian"])
    dataset = ("val_dataloader.dataset={'type': 'JRDBDataset', 'data_root': '%s', 'split': 'all', 'labels': False, "
               "'load_laser': False}" % (shared_data / "jrdb"))
    tool("visualize")([os.path.join(REPO, "configs/_base_/datasets/jrdb_3d.py"), "--dump", str(tmp_path / "dump"),
                       "--out", str(tmp_path / "vis"), "--cfg-options", dataset])
    assert _pngs(tmp_path / "vis") == ["jrdb_3d_0_pred_bev.png", "jrdb_3d_0_pred_camera.png"]


def test_laser_predictions_are_drawn_from_a_dump(tmp_path):
    from lidar3d.config import Config
    from lidar3d.registry import DATASETS, build

    cfg = os.path.join(REPO, "configs/_base_/datasets/sim2d_drow.py")
    options = ["val_dataloader.dataset.num_samples=2", "val_dataloader.dataset.seq_len=10"]
    c = Config.fromfile(cfg)
    c.merge_from_dotlist(options)
    sample = build(c.val_dataloader.dataset.to_dict(), DATASETS)[1]
    gt = sample["gt_centers"]
    det = np.concatenate([gt[:1] + 0.1, [[3.0, -4.0]]]) if len(gt) else np.array([[3.0, -4.0]])
    seq, frame = laser_frame(sample["meta"])
    write_laser2d_results(str(tmp_path / "dump" / "detections" / seq / f"{frame}.txt"), det, np.full(len(det), 0.9))
    tool("visualize")([cfg, "--dump", str(tmp_path / "dump"), "--indices", "1", "--out", str(tmp_path / "vis"),
                       "--cfg-options"] + options)
    assert _pngs(tmp_path / "vis") == ["sim2d_drow_1_pred_laser.png"]


def test_segmentation_predictions_are_drawn_from_a_dump(tmp_path):
    from lidar3d.config import Config
    from lidar3d.evaluation.seg_result_writer import write_label_file
    from lidar3d.registry import DATASETS, build

    cfg = os.path.join(REPO, "configs/_base_/datasets/simrooms.py")
    options = ["val_dataloader.dataset.num_points=2000"]
    c = Config.fromfile(cfg)
    c.merge_from_dotlist(options)
    sample = build(c.val_dataloader.dataset.to_dict(), DATASETS)[0]
    write_label_file(str(tmp_path / "dump" / "seg" / f"{sample['meta']['scene_id']}.txt"),
                     np.maximum(sample["pts_semantic_mask"], 0))
    tool("visualize")([cfg, "--dump", str(tmp_path / "dump"), "--out", str(tmp_path / "vis"),
                       "--cfg-options"] + options)
    assert _pngs(tmp_path / "vis") == ["simrooms_0_pred_semantic.png"]
