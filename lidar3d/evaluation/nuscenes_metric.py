"""nuScenes detection metric (mAP, NDS) through the official ``nuscenes-devkit`` ``DetectionEval``."""
from __future__ import annotations

import os
import tempfile
from typing import Dict, Optional, Sequence

import numpy as np

from ..registry import METRICS
from .base import BaseMetric
from .detection_ap import BOX_KEYS, LABEL_KEYS, SCORE_KEYS, get_field
from .nuscenes_result_writer import predictions_to_nuscenes_records, write_nuscenes_results
from ..datasets.nuscenes_dataset import NUSCENES_CLASSES


def run_detection_eval(data_root: str, version: str, eval_set: str, result_path: str, output_dir: str,
                       config: str = "detection_cvpr_2019", verbose: bool = False) -> Dict:
    """Evaluate a results JSON with the devkit; returns its metrics summary dict."""
    from nuscenes import NuScenes
    from nuscenes.eval.common.config import config_factory
    from nuscenes.eval.detection.evaluate import DetectionEval

    nusc = NuScenes(version=version, dataroot=data_root, verbose=verbose)
    evaluator = DetectionEval(nusc, config=config_factory(config), result_path=result_path, eval_set=eval_set,
                              output_dir=output_dir, verbose=verbose)
    metrics, _ = evaluator.evaluate()
    return metrics.serialize()


@METRICS.register()
class NuScenesMetric(BaseMetric):
    """mAP / NDS / per-class AP of LiDAR-frame predictions on a nuScenes split (official devkit).

    Every sample of ``eval_set`` in the tables must be predicted (the devkit checks this). Needs
    ``meta['sample_token']`` and ``meta['lidar2global']`` from :class:`NuScenesDataset`. The results JSON
    is written to ``result_path`` (a temporary folder when None).
    """

    primary = "nuscenes/NDS"

    def __init__(self, data_root: str, version: str = "v1.0-trainval", eval_set: str = "val",
                 classes: Optional[Sequence[str]] = None, result_path: Optional[str] = None,
                 config: str = "detection_cvpr_2019", max_boxes_per_sample: int = 500):
        super().__init__()

        self.data_root, self.version, self.eval_set = data_root, version, eval_set
        self.classes = tuple(classes or NUSCENES_CLASSES)
        self.result_path, self.config, self.max_boxes = result_path, config, max_boxes_per_sample

    def process(self, predictions, batch) -> None:
        for pred, meta in zip(predictions, batch["meta"]):
            scores = get_field(pred, SCORE_KEYS, what="scores").reshape(-1)
            order = np.argsort(-scores, kind="stable")[:self.max_boxes]
            boxes = get_field(pred, BOX_KEYS, what="boxes")
            boxes = boxes.reshape(len(scores), -1)[order] if len(scores) else np.zeros((0, 9))
            labels = get_field(pred, LABEL_KEYS, what="labels").reshape(-1)[order]
            self.results.append((meta["sample_token"], predictions_to_nuscenes_records(
                meta["sample_token"], boxes, scores[order], labels, self.classes, meta["lidar2global"])))

    def compute(self, results) -> Dict[str, float]:
        records = {tok: recs for tok, recs in results}
        if not any(records.values()):
            # the devkit cannot evaluate a results file without a single box; its answer would be
            # AP 0 for every class and all TP errors at their cap of 1, so NDS = 0
            out = {"nuscenes/mAP": 0.0, "nuscenes/NDS": 0.0}
            out.update({f"nuscenes/AP_{c}": 0.0 for c in self.classes})
            return out
        with tempfile.TemporaryDirectory() as tmp:
            path = self.result_path or os.path.join(tmp, "results_nusc.json")
            write_nuscenes_results(path, records)
            summary = run_detection_eval(self.data_root, self.version, self.eval_set, path,
                                         os.path.join(tmp, "eval"), self.config)
        out = {"nuscenes/mAP": float(summary["mean_ap"]), "nuscenes/NDS": float(summary["nd_score"])}
        for name, ap in summary["mean_dist_aps"].items():
            out[f"nuscenes/AP_{name}"] = float(ap)
        for name, err in summary["tp_errors"].items():
            out[f"nuscenes/{name}"] = float(err)
        for cls, errs in summary["label_tp_errors"].items():
            for name, err in errs.items():
                out[f"nuscenes/{cls}_{name}"] = float(err)
        return out
