#!/usr/bin/env python
"""Draw samples of a dataset as PNGs (headless matplotlib): the ground truth, or a model's predictions against it.

    python tools/visualize.py configs/_base_/datasets/sim2d_drow.py --indices 0 5 --out vis/
    python tools/visualize.py configs/_base_/datasets/sim3d_jrdb.py --split val --out vis/
    python tools/visualize.py configs/_base_/datasets/simrooms.py --cfg-options val_dataloader.dataset.num_points=20000
    python tools/visualize.py CONFIG --checkpoint CKPT [--indices ...] [--split val|test] [--score-thr 0.3] --out vis/
    python tools/visualize.py CONFIG --dump DUMP_DIR --out vis/     # predictions of tools/test.py --dump
    python tools/visualize.py CONFIG --checkpoint CKPT --data-config OTHER.py   # CONFIG's model on OTHER's data

The dataset is the config's ``<split>_dataloader.dataset`` (default ``val``). Per sample it writes
``<name>_<index>_laser.png`` (2D scans + person centres) when the sample has ``scans``,
``_bev.png`` (points coloured by height or RGB, with boxes) and ``_semantic.png`` when it has
``points``, and ``_camera.png`` when it carries camera calibration.

With ``--checkpoint`` (the model of CONFIG runs on each sample) or ``--dump`` (the sample's file of a
``tools/test.py --dump`` folder is read back) it draws the predictions instead: ``_pred_bev.png`` and
``_pred_camera.png`` for 3D boxes (the camera where the sample has one: KITTI image_2, the JRDB
stitched panorama, the synthetic pinhole camera), ``_pred_laser.png`` for 2D centres and
``_pred_semantic.png`` for segmentation. Detections with a score below ``--score-thr`` are left out; the
rest are matched to the ground truth by the rule of the config's evaluator
(:mod:`lidar3d.evaluation.prediction_matching`): true positives green, false positives red, missed
ground truth orange, matched ground truth grey dashed; on a frame without labels predictions are blue.
A config without an evaluator matches centres within 0.5 m and boxes at BEV IoU 0.5. ``--match-threshold``
replaces the evaluator's IoU (or radius).
``--data-config`` takes the dataloaders and evaluators from another config (``--cfg-options`` apply
after that merge), so a model trained on one dataset can be drawn on another; box labels are matched to
the dataset's classes by name.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

DATA_KEYS = ("train_dataloader", "val_dataloader", "test_dataloader", "val_evaluator", "test_evaluator")


def parse_args(argv=None):
    p = argparse.ArgumentParser(description="Draw dataset samples (and a model's predictions) as PNG images.")
    p.add_argument("config", help="config file with <split>_dataloader.dataset (and the model, for --checkpoint)")
    p.add_argument("--split", default="val", choices=["train", "val", "test"], help="which dataloader's dataset")
    p.add_argument("--indices", type=int, nargs="+", default=[0], help="sample indices to draw")
    p.add_argument("--out", default="vis", help="output folder")
    p.add_argument("--extent", type=float, default=None, help="half width of the BEV window in metres")
    p.add_argument("--cfg-options", nargs="+", default=[], metavar="KEY=VALUE", help="override config keys")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--checkpoint", help="run the config's model with these weights and draw its predictions")
    src.add_argument("--dump", metavar="DIR", help="draw the predictions of a tools/test.py --dump folder")
    p.add_argument("--data-config", help="take the dataloaders and evaluators from this config instead")
    p.add_argument("--score-thr", type=float, default=0.3, help="draw detections with at least this score")
    p.add_argument("--match-threshold", type=float, default=None,
                   help="IoU (or radius in metres) of the matching instead of the evaluator's")
    p.add_argument("--device", default="cpu", help="device for --checkpoint (cpu, cuda, cuda:K)")
    return p.parse_args(argv)


def draw_sample(sample, prefix, class_names=None, extent=None):
    """Write every view that applies to ``sample``; returns the written paths."""
    from lidar3d.visualization.bev_laser2d import plot_laser2d_sample
    from lidar3d.visualization.bev_points import plot_points_bev
    from lidar3d.visualization.camera_view import plot_camera_view

    written = []
    if "scans" in sample:
        written.append(prefix + "_laser.png")
        plot_laser2d_sample(sample, written[-1], extent=extent or 12.0)
    if "points" in sample:
        written.append(prefix + "_bev.png")
        plot_points_bev(sample, written[-1], class_names=class_names, extent=extent,
                        point_size=1.5 if sample["points"].shape[1] >= 6 else 0.8)
        if "pts_semantic_mask" in sample:
            written.append(prefix + "_semantic.png")
            plot_points_bev(sample, written[-1], color_by="semantic", extent=extent,
                            point_size=1.5 if sample["points"].shape[1] >= 6 else 0.8)
    if "calib" in sample.get("meta", {}) and "gt_bboxes_2d" in sample:
        written.append(prefix + "_camera.png")
        plot_camera_view(sample, written[-1])
    return written


def predict(model, sample, device):
    """The model's prediction dict for one sample, as numpy arrays."""
    import torch

    from lidar3d.datasets.collate import collate, move_to
    from lidar3d.evaluation.detection_ap import to_numpy

    with torch.no_grad():
        pred = model.predict(move_to(collate([sample]), device))[0]
    return {k: to_numpy(v) for k, v in pred.items()}


def relabel(labels, from_classes, to_classes):
    """Box labels indexing ``from_classes`` -> indices into ``to_classes`` by (case-blind) name; -1 if absent."""
    import numpy as np

    if not from_classes or not to_classes or [c.lower() for c in from_classes] == [c.lower() for c in to_classes]:
        return np.asarray(labels, dtype=np.int64)
    lower = [c.lower() for c in to_classes]
    table = np.array([lower.index(c.lower()) if c.lower() in lower else -1 for c in from_classes], dtype=np.int64)
    return table[np.asarray(labels, dtype=np.int64)]


def draw_predictions(sample, pred, prefix, rule, classes, score_thr, extent=None, dataset=None):
    """Write the prediction views of one sample (module docstring); returns the written paths."""
    import numpy as np

    from lidar3d.evaluation.prediction_matching import match_boxes, match_centers
    from lidar3d.visualization.bev_points import plot_points_bev
    from lidar3d.visualization.prediction_bev import plot_predictions_bev
    from lidar3d.visualization.prediction_camera import plot_predictions_camera
    from lidar3d.visualization.prediction_laser2d import plot_predictions_laser2d
    from lidar3d.visualization.sample_camera import sample_camera

    written = []
    if "centers" in pred:
        radius = rule.class_threshold(None) if rule.kind in ("distance", "jrdb") and rule.iou_type == "centroid" \
            else 0.5
        status = match_centers(pred["centers"], pred["scores"], sample.get("gt_centers", np.zeros((0, 2))), radius,
                               score_thr)
        written.append(prefix + "_pred_laser.png")
        plot_predictions_laser2d(sample, pred["centers"], pred["scores"], status, radius, written[-1],
                                 score_thr=score_thr, extent=extent or 12.0)
    if "pts_semantic_mask" in pred:
        written.append(prefix + "_pred_semantic.png")
        plot_points_bev(dict(sample, pts_semantic_mask=np.asarray(pred["pts_semantic_mask"])), written[-1],
                        color_by="semantic", extent=extent, title="predicted classes",
                        point_size=1.5 if sample["points"].shape[1] >= 6 else 0.8)
    if "boxes_3d" in pred:
        labels = np.asarray(pred["labels_3d"], dtype=np.int64).reshape(-1)
        scores = np.asarray(pred["scores_3d"], dtype=np.float64).reshape(-1)
        gt = sample.get("gt_boxes", np.zeros((0, 7)))
        status = match_boxes(rule, pred["boxes_3d"], np.where(labels >= 0, scores, -np.inf), labels, gt,
                             sample.get("gt_labels", np.zeros(len(gt), np.int64)), classes, score_thr)
        text = rule.describe(classes[0] if classes else None)
        written.append(prefix + "_pred_bev.png")
        plot_predictions_bev(sample, pred["boxes_3d"], scores, status, written[-1], class_names=classes,
                             det_labels=labels, rule_text=text, score_thr=score_thr, extent=extent)
        camera = sample_camera(sample, dataset)
        if camera is not None:
            written.append(prefix + "_pred_camera.png")
            plot_predictions_camera(sample, camera, pred["boxes_3d"], scores, status, written[-1], rule_text=text,
                                    score_thr=score_thr)
    return written


def build_config(args):
    from lidar3d.config import Config

    cfg = Config.fromfile(args.config)
    if args.data_config:
        data = Config.fromfile(args.data_config)
        for key in DATA_KEYS:
            if key in data:
                cfg[key] = data[key]
            elif key in cfg:
                del cfg[key]
    cfg.merge_from_dotlist(args.cfg_options)
    return cfg


def main(argv=None):
    args = parse_args(argv)
    from lidar3d.evaluation.prediction_dump import class_names_from_cfg, read_dumped_prediction
    from lidar3d.evaluation.prediction_matching import matching_rule
    from lidar3d.registry import DATASETS, MODELS, build

    cfg = build_config(args)
    key = f"{args.split}_dataloader"
    if key not in cfg or "dataset" not in cfg[key]:
        raise SystemExit(f"{args.config}: no {key}.dataset to draw")
    ds_cfg = cfg[key]["dataset"]
    ds_cfg = ds_cfg.to_dict() if hasattr(ds_cfg, "to_dict") else dict(ds_cfg)
    predicting = bool(args.checkpoint or args.dump)
    try:  # as the runner builds its evaluation datasets
        dataset = build(dict(ds_cfg, test_mode=ds_cfg.get("test_mode", True)) if predicting else ds_cfg, DATASETS)
    except TypeError:
        dataset = build(ds_cfg, DATASETS)
    os.makedirs(args.out, exist_ok=True)
    name = os.path.splitext(os.path.basename(args.config))[0]
    classes = getattr(dataset, "DET_CLASSES", None) or dataset.metainfo.get("classes")
    model = None
    evaluator = cfg.get(f"{args.split}_evaluator") or cfg.get("val_evaluator")
    evaluator = evaluator.to_dict() if hasattr(evaluator, "to_dict") else evaluator
    model_classes = class_names_from_cfg(cfg)
    if args.checkpoint:
        from lidar3d.engine.checkpoint import load_model_weights

        if "model" not in cfg:
            raise SystemExit(f"{args.config}: no model to run the checkpoint with")
        model = build(cfg.model.to_dict(), MODELS).to(args.device)
        load_model_weights(model, args.checkpoint, strict=True)
        model.eval()
    for i in args.indices:
        if not 0 <= i < len(dataset):
            raise SystemExit(f"index {i} out of range: the dataset has {len(dataset)} samples")
        sample, prefix = dataset[i], os.path.join(args.out, f"{name}_{i}")
        if not predicting:
            written = draw_sample(sample, prefix, classes, args.extent)
        else:
            if model is not None:
                pred = predict(model, sample, args.device)
                if "labels_3d" in pred:
                    pred["labels_3d"] = relabel(pred["labels_3d"], model_classes, classes)
            else:
                pred = read_dumped_prediction(args.dump, sample.get("meta", {}), classes)
            rule = matching_rule(evaluator, args.match_threshold, centers="centers" in pred) \
                if "centers" in pred or "boxes_3d" in pred else None
            written = draw_predictions(sample, pred, prefix, rule, classes, args.score_thr, args.extent, dataset)
        for path in written:
            print(path)


if __name__ == "__main__":
    main()
