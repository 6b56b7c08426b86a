"""tools/test.py --dump: each result format written by PredictionDump reads back to the predictions."""
import json
import os

import numpy as np
import pytest
import torch

from _tiny_detectors import REPO, tiny_centerpoint_kitti, tool, train_tiny
from lidar3d.config import Config
from lidar3d.datasets.io.errors import DataFormatError
from lidar3d.datasets.kitti_calib import complete_calib
from lidar3d.datasets.scannet_classes import SEG_NYU40_IDS, benchmark_to_nyu40, map_nyu40
from lidar3d.evaluation.box_result_writer import read_box_results, write_box_results
from lidar3d.evaluation.laser2d_result_writer import read_laser2d_results, write_laser2d_results
from lidar3d.evaluation.prediction_dump import PredictionDump, class_names_from_cfg, read_dumped_prediction
from lidar3d.evaluation.seg_result_writer import read_label_file, write_label_file


def _kitti_calib():
    """A calibration with KITTI's geometry (camera 2 looking along LiDAR x, 0.27 m behind, slightly tilted)."""
    r0 = np.array([[0.9999, 0.0098, -0.0074], [-0.0099, 0.9999, -0.0043], [0.0074, 0.0044, 1.0]])
    tr = np.array([[0.0, -1.0, 0.0, 0.0], [0.0, 0.0, -1.0, -0.08], [1.0, 0.0, 0.0, -0.27]])
    p2 = np.array([[721.5, 0.0, 609.6, 44.9], [0.0, 721.5, 172.9, 0.2], [0.0, 0.0, 1.0, 0.003]])
    return complete_calib(dict(P2=p2, R0_rect=r0, Tr_velo_to_cam=tr))


def test_laser2d_files_round_trip_and_keep_the_dr_spaam_layout(tmp_path):
    centers = np.array([[1.25, -3.5], [10.0, 0.125], [-2.0, 4.0]], np.float32)
    scores = np.array([0.9, 0.5, 0.01], np.float32)
    path = write_laser2d_results(str(tmp_path / "seq" / "000001.txt"), centers, scores)
    text = open(path).read()
    lines = text.split("\n")
    assert len(lines) == 3 and not text.endswith("\n")                  # the reference reader splits on \n
    assert all(len(ln.split()) == 17 and ln.startswith("Pedestrian 0 0 0 ") for ln in lines)
    back = read_laser2d_results(path)
    np.testing.assert_array_equal(back["centers"], centers)
    np.testing.assert_array_equal(back["scores"], scores)
    gt = write_laser2d_results(str(tmp_path / "gt.txt"), centers[:2], occluded=[0, 1])
    g = read_laser2d_results(gt)
    assert g["occluded"].tolist() == [0, 1] and g["scores"].tolist() == [1.0, 1.0]
    assert [ln.split()[2] for ln in open(gt).read().split("\n")] == ["0", "1"]
    empty = write_laser2d_results(str(tmp_path / "empty.txt"), np.zeros((0, 2)), np.zeros(0))
    assert open(empty).read() == "" and read_laser2d_results(empty)["centers"].shape == (0, 2)
    (tmp_path / "bad.txt").write_text("Pedestrian 0 0 0 1.0 2.0 0.5\n")
    with pytest.raises(DataFormatError, match=r"bad\.txt:1: expected 17 fields"):
        read_laser2d_results(tmp_path / "bad.txt")
    with pytest.raises(ValueError, match="NaN"):
        write_laser2d_results(str(tmp_path / "nan.txt"), [[np.nan, 0.0]], [0.5])


def test_label_files_and_the_nyu40_mapping_round_trip(tmp_path):
    labels = np.array([0, 19, 4, 4, 13, 1], np.int64)
    path = write_label_file(str(tmp_path / "seg" / "room.txt"), labels)
    np.testing.assert_array_equal(read_label_file(path), labels)
    nyu = benchmark_to_nyu40(labels)
    assert nyu.tolist() == [1, 39, 5, 5, 16, 2] and set(nyu) <= set(SEG_NYU40_IDS)
    np.testing.assert_array_equal(map_nyu40(nyu, SEG_NYU40_IDS), labels)
    with pytest.raises(ValueError, match="class index -1"):
        benchmark_to_nyu40([3, -1])
    (tmp_path / "bad.txt").write_text("3\n4\nwall\n")
    with pytest.raises(DataFormatError, match=r"bad\.txt:3: label 'wall'"):
        read_label_file(tmp_path / "bad.txt")


def test_box_json_is_strict_and_round_trips(tmp_path):
    boxes = np.array([[1.0, 2.0, -0.5, 4.2, 1.8, 1.6, 0.3], [-3.0, 0.5, 0.1, 0.6, 0.6, 1.7, -2.9]])
    path = write_box_results(str(tmp_path / "b.json"), boxes, [0.8, 0.4], [0, 1], ["car", "pedestrian"])
    doc = read_box_results(path)
    np.testing.assert_array_equal(doc["boxes_3d"], boxes)
    assert doc["scores_3d"].tolist() == [0.8, 0.4] and doc["labels_3d"].tolist() == [0, 1]
    assert doc["class_names"] == ["car", "pedestrian"]
    with pytest.raises(ValueError, match="NaN/inf"):
        write_box_results(str(tmp_path / "n.json"), boxes, [np.nan, 0.4], [0, 1], ["car", "pedestrian"])
    with pytest.raises(ValueError, match="does not index"):
        write_box_results(str(tmp_path / "n.json"), boxes, [0.8, 0.4], [0, 2], ["car", "pedestrian"])
    (tmp_path / "nan.json").write_text('{"boxes_3d": [], "scores_3d": [NaN], "labels_3d": [], "class_names": []}')
    with pytest.raises(DataFormatError, match="not strict JSON"):
        read_box_results(tmp_path / "nan.json")
    (tmp_path / "keys.json").write_text('{"boxes_3d": []}')
    with pytest.raises(DataFormatError, match="missing keys"):
        read_box_results(tmp_path / "keys.json")


def test_kitti_results_round_trip_camera_and_lidar(tmp_path):
    calib = _kitti_calib()
    boxes = np.array([[12.0, 3.0, -0.9, 4.1, 1.7, 1.5, 0.4], [25.5, -6.2, -0.7, 0.8, 0.6, 1.8, -1.2],
                      [-5.0, 1.0, -0.8, 4.0, 1.7, 1.5, 0.0]], np.float32)        # the last one is behind the camera
    pred = dict(boxes_3d=torch.from_numpy(boxes), scores_3d=torch.tensor([0.91, 0.45, 0.7]),
                labels_3d=torch.tensor([0, 1, 0]))
    meta = dict(dataset="kitti", frame_id="000042", calib=calib, image_shape=(375, 1242))
    dump = PredictionDump(str(tmp_path), classes=["Car", "Pedestrian", "Cyclist"])
    dump.process([pred], dict(meta=[meta]))
    lines = open(tmp_path / "kitti" / "000042.txt").read().splitlines()
    assert [ln.split()[0] for ln in lines] == ["Car", "Pedestrian"] and all(len(ln.split()) == 16 for ln in lines)
    back = read_dumped_prediction(str(tmp_path), meta, ["Car", "Pedestrian", "Cyclist"])
    np.testing.assert_allclose(back["boxes_3d"], boxes[:2], atol=0.011)    # label_2 keeps 2 decimals
    np.testing.assert_allclose(back["scores_3d"], [0.91, 0.45], atol=1e-4)
    assert back["labels_3d"].tolist() == [0, 1]
    assert dump.compute(dump.results) == {}


def test_nuscenes_results_load_with_the_devkit_and_read_back(tmp_path):
    pytest.importorskip("nuscenes")
    from nuscenes.eval.common.loaders import load_prediction
    from nuscenes.eval.detection.data_classes import DetectionBox

    from lidar3d.datasets.nuscenes_geometry import pose_matrix

    classes = ["car", "pedestrian", "bicycle"]
    lidar2global = pose_matrix([410.0, 1180.0, 1.8], [0.9238795, 0.0, 0.0, 0.3826834])
    boxes = np.array([[5.0, -2.0, -1.0, 4.5, 1.9, 1.6, 0.2, 3.0, 0.5],
                      [12.0, 4.0, -0.9, 0.7, 0.6, 1.8, -1.0, 0.0, 0.0]])
    dump = PredictionDump(str(tmp_path), classes=classes)
    metas = [dict(dataset="nuscenes", sample_token="tok_a", lidar2global=lidar2global),
             dict(dataset="nuscenes", sample_token="tok_b", lidar2global=lidar2global)]
    preds = [dict(boxes_3d=boxes, scores_3d=np.array([0.3, 0.8]), labels_3d=np.array([0, 1])),
             dict(boxes_3d=np.zeros((0, 9)), scores_3d=np.zeros(0), labels_3d=np.zeros(0, np.int64))]
    dump.process(preds, dict(meta=metas))
    assert dump.compute(dump.results) == {}
    path = tmp_path / "nuscenes" / "results_nusc.json"
    loaded, meta = load_prediction(str(path), 500, DetectionBox)
    assert sorted(loaded.sample_tokens) == ["tok_a", "tok_b"] and meta["use_lidar"] is True
    assert [b.detection_name for b in loaded.boxes["tok_a"]] == ["pedestrian", "car"]   # sorted by score
    back = read_dumped_prediction(str(tmp_path), metas[0], classes)
    np.testing.assert_allclose(back["boxes_3d"], boxes[[1, 0]], atol=1e-9)
    assert back["labels_3d"].tolist() == [1, 0] and back["scores_3d"].tolist() == [0.8, 0.3]
    assert json.load(open(path))["results"]["tok_b"] == []


def test_laser_segmentation_and_box_predictions_go_to_their_folders(tmp_path):
    dump = PredictionDump(str(tmp_path), classes=["pedestrian"])
    det = dict(centers=np.array([[1.0, 2.0], [3.5, -1.25]], np.float32), scores=np.array([0.7, 0.2], np.float32))
    jrdb = dict(dataset="jrdb", sequence="bytes-cafe-2019-02-07_0", frame=123,
                frame_id="bytes-cafe-2019-02-07_0/000123", gt_num_laser_points=np.array([12, 3]))
    dump.process([det], dict(meta=[jrdb], gt_centers=[np.array([[1.1, 2.0], [8.0, 8.0]], np.float32)]))
    back = read_dumped_prediction(str(tmp_path), jrdb)
    np.testing.assert_array_equal(back["centers"], det["centers"])
    np.testing.assert_array_equal(back["scores"], det["scores"])
    gt = read_laser2d_results(tmp_path / "groundtruth" / "bytes-cafe-2019-02-07_0" / "000123.txt")
    assert gt["occluded"].tolist() == [0, 1]                      # 3 laser points: not visible
    sim2d = dict(dataset="Sim2DLaser", seq_id=3, frame_id=17, visible=np.zeros(0, bool))
    dump.process([dict(centers=np.zeros((0, 2)), scores=np.zeros(0))],
                 dict(meta=[sim2d], gt_centers=[np.zeros((0, 2))]))
    assert (tmp_path / "detections" / "0003" / "000017.txt").read_text() == ""

    seg = np.array([2, 0, 7, 19])
    scene = dict(dataset="scannet", frame_id="scene0011_00")
    dump.process([dict(pts_semantic_mask=torch.from_numpy(seg))], dict(meta=[scene]))
    assert (tmp_path / "scannet" / "scene0011_00.txt").read_text().split() == ["3", "1", "8", "39"]
    np.testing.assert_array_equal(read_dumped_prediction(str(tmp_path), scene)["pts_semantic_mask"], seg)
    rooms = dict(dataset="SimRooms", scene_id="sim_val_00004", frame_id=4)
    dump.process([dict(pts_semantic_mask=seg)], dict(meta=[rooms]))
    np.testing.assert_array_equal(read_label_file(tmp_path / "seg" / "sim_val_00004.txt"), seg)

    sim3d = dict(dataset="Sim3DLidar", sample_idx=7, seq_id=0, frame_id=7, classes=("car", "pedestrian"))
    boxes = np.array([[4.0, 1.0, 0.0, 0.6, 0.6, 1.7, 0.5]], np.float32)
    PredictionDump(str(tmp_path)).process([dict(boxes_3d=boxes, scores_3d=np.array([0.6]), labels_3d=np.array([1]))],
                                          dict(meta=[sim3d]))
    doc = read_box_results(tmp_path / "boxes" / "000007.json")
    assert doc["class_names"] == ["car", "pedestrian"] and doc["labels_3d"].tolist() == [1]
    np.testing.assert_allclose(read_dumped_prediction(str(tmp_path), sim3d)["boxes_3d"], boxes, atol=1e-6)

    with pytest.raises(ValueError, match="cannot be used as a file name"):
        dump.process([dict(pts_semantic_mask=seg)], dict(meta=[dict(scene_id="../outside")]))
    with pytest.raises(ValueError, match="need class names"):
        PredictionDump(str(tmp_path)).process([dict(boxes_3d=boxes, scores_3d=[0.6], labels_3d=[0])],
                                              dict(meta=[dict(sample_idx=1)]))
    with pytest.raises(FileNotFoundError, match="no dumped prediction for sample 000099"):
        read_dumped_prediction(str(tmp_path), dict(sample_idx=99))


def test_class_names_come_from_the_model_then_the_evaluator():
    cfg = dict(model=dict(class_names=["a", "b"]), val_evaluator=dict(classes=["x"]))
    assert class_names_from_cfg(cfg) == ["a", "b"]
    assert class_names_from_cfg(dict(model=dict(), val_evaluator=dict(type="BoxAP", class_names=["x"]))) == ["x"]
    assert class_names_from_cfg(dict(model=dict(), val_evaluator=dict(type="DistanceAP"))) is None


def test_test_tool_dumps_drow_detections_and_prints_metrics(tmp_path, capsys):
    cfg = Config.fromfile(os.path.join(REPO, "configs/demo/drow_sim2d_tiny.py"))
    cfg.merge_from_dotlist(["train_cfg.max_epochs=1", "train_dataloader.dataset.num_samples=8",
                            "val_dataloader.dataset.num_samples=6", f"work_dir='{tmp_path / 'work'}'"])
    cfg_path, ckpt = train_tiny(cfg, tmp_path, "drow_tiny")
    capsys.readouterr()
    metrics = tool("test")([cfg_path, ckpt, "--device", "cpu", "--dump", str(tmp_path / "dump")])
    printed = capsys.readouterr().out
    assert "AP_0.5" in metrics and json.loads(printed[printed.index("{"):]) == metrics
    for folder in ("detections", "groundtruth"):
        files = sorted(os.listdir(tmp_path / "dump" / folder / "0000"))
        assert files == [f"{i:06d}.txt" for i in range(6)]
    from lidar3d.registry import DATASETS, build

    dataset = build(cfg.val_dataloader.dataset.to_dict(), DATASETS)
    for i in range(6):
        gt = read_laser2d_results(tmp_path / "dump" / "groundtruth" / "0000" / f"{i:06d}.txt")
        np.testing.assert_array_equal(gt["centers"], dataset[i]["gt_centers"])
        assert (gt["scores"] == 1).all()


def test_test_tool_dumps_kitti_files_for_the_real_frame(shared_data, tmp_path):
    from lidar3d.datasets.kitti_label import read_kitti_label

    cfg = tiny_centerpoint_kitti(shared_data / "kitti", tmp_path / "work")
    cfg_path, ckpt = train_tiny(cfg, tmp_path, "kitti_tiny")
    metrics = tool("test")([cfg_path, ckpt, "--device", "cpu", "--dump", str(tmp_path / "dump")])
    assert "kitti/mAP_3d_moderate_R40" in metrics
    assert os.listdir(tmp_path / "dump") == ["kitti"] and os.listdir(tmp_path / "dump" / "kitti") == ["000001.txt"]
    annos = read_kitti_label(tmp_path / "dump" / "kitti" / "000001.txt")
    assert len(annos["name"]) >= 1 and np.isfinite(annos["score"]).all() and (annos["location"][:, 2] > 0).all()
