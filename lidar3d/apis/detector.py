"""Streaming person detector for a robot's 2D laser: one scan in, person centres and scores out.

    det = Detector.from_config('configs/lidar2d/dr_spaam_rt_sim2d.py', 'work_dirs/rt/latest.pth',
                               scan_angles=np.linspace(-1.96, 1.96, 450))
    for ranges in laser:                     # ranges: [P] metres, NaN / inf / 0 = no return
        centers, scores = det(ranges)        # [K, 2] metres (x forward, y left), [K] in [0, 1]
    det.reset()                              # new sequence: forget the DR-SPAAM template

The angular grid is given once (``scan_angles``, or ROS-style ``angle_min`` / ``angle_increment``
and the number of beams). Cutouts are metric, so a model trained on one sensor runs on another
(e.g. DROW's 450 beams and JRDB's 1091) without retraining; changing the grid resets the state.
``backend='onnxruntime'`` runs the network through an exported ONNX model (see ``lidar3d.export``).
After each call ``last`` holds the per-point votes, their detection assignment and, for DR-SPAAM,
the attention weights over the previous template (used by :mod:`.tracklets`).
"""
from __future__ import annotations

import time
from typing import Any, Dict, Optional, Tuple

import numpy as np
import torch

from ..models.lidar2d.cutout import sanitize_ranges
from ..config import Config
from ..registry import MODELS, build
from ..engine.checkpoint import load_model_weights
from ..export.onnx_lidar2d import OnnxStreamer


class Detector:
    """Stateful wrapper of a trained DROW / DR-SPAAM model (see module docstring)."""

    def __init__(self, model: torch.nn.Module, scan_angles=None, device: Optional[str] = None,
                 backend: str = "torch", score_thresh: Optional[float] = None, onnx_path: Optional[str] = None):
        if backend not in ("torch", "onnxruntime"):
            raise ValueError(f"Detector backend must be 'torch' or 'onnxruntime', got {backend!r}")
        self.device = torch.device(device) if device else next(model.parameters()).device
        self.model = model.to(self.device).eval()
        if score_thresh is not None:
            self.model.postprocess_cfg["score_thresh"] = float(score_thresh)
        self.backend = backend
        self._onnx_path = onnx_path
        self._runner = None
        self.angles: Optional[torch.Tensor] = None
        self.centre_index: Optional[torch.Tensor] = None
        self.state = None
        self.last: Dict[str, Any] = {}
        self.timings: Dict[str, float] = {}
        if scan_angles is not None:
            self.set_angles(scan_angles)

    @classmethod
    def from_config(cls, config, checkpoint: Optional[str] = None, cfg_options=None, **kwargs) -> "Detector":
        """Build the model named by a config file (or Config) and load ``checkpoint`` weights into it."""

        cfg = Config.fromfile(config) if isinstance(config, str) else config
        if cfg_options:
            cfg.merge_from_dotlist(cfg_options)
        model_cfg = cfg.model.to_dict() if hasattr(cfg.model, "to_dict") else dict(cfg.model)
        model = build(model_cfg, MODELS)
        if checkpoint:
            load_model_weights(model, checkpoint)
        return cls(model, **kwargs)

    def set_angles(self, scan_angles=None, angle_min: Optional[float] = None,
                   angle_increment: Optional[float] = None, num_beams: Optional[int] = None) -> None:
        """Give the sensor's angular grid (radians, increasing) and reset the state."""
        if scan_angles is None:
            if angle_min is None or angle_increment is None or num_beams is None:
                raise ValueError("set_angles needs scan_angles, or angle_min, angle_increment and num_beams")
            scan_angles = angle_min + angle_increment * np.arange(int(num_beams))
        angles = torch.as_tensor(np.asarray(scan_angles, dtype=np.float32), device=self.device).reshape(-1)
        if angles.numel() < 2 or not bool(torch.all(angles[1:] > angles[:-1])):
            raise ValueError(f"scan_angles must be >= 2 increasing angles (radians), got {angles.numel()} values")
        self.angles = angles
        self.centre_index = self.model.centre_index(angles)
        self.reset()

    def reset(self) -> None:
        """Forget the temporal state (DR-SPAAM template, DROW's past scans)."""
        self.state = None
        if self._runner is not None:
            self._runner.reset()

    def _onnx_runner(self):
        if self._runner is None:
            self._runner = OnnxStreamer(self.model, self._onnx_path)
        return self._runner

    @torch.no_grad()
    def __call__(self, ranges) -> Tuple[np.ndarray, np.ndarray]:
        """Detect persons in one scan ``ranges [P]`` (metres); returns ``centers [K, 2]``, ``scores [K]``."""
        if self.angles is None:
            raise RuntimeError("Detector: call set_angles(...) (or pass scan_angles=) before the first scan")
        t0 = time.perf_counter()
        ranges = np.asarray(ranges, dtype=np.float32)
        if ranges.ndim != 1:
            raise ValueError(f"Detector: one scan is a 1-D array of ranges [P], got shape {tuple(ranges.shape)} "
                             f"(call the detector once per scan, oldest first)")
        scan = torch.as_tensor(ranges, device=self.device)
        if scan.numel() != self.angles.numel():
            raise ValueError(f"Detector: the scan has {scan.numel()} ranges but the angular grid has "
                             f"{self.angles.numel()} beams; call set_angles() for a different sensor")
        scan = sanitize_ranges(scan, self.model.max_range)[None]
        index = self.centre_index[None]
        if self.backend == "torch":
            out, self.state = self.model.step(scan, self.angles, index, self.state)
        else:
            out = self._onnx_runner().step(scan, self.angles, index)
        t1 = time.perf_counter()
        ranges_c, angles_c = scan[:, self.centre_index], self.angles[self.centre_index][None]
        det = self.model.detections(out, ranges_c, angles_c, with_assignment=True)[0]
        t2 = time.perf_counter()
        self.timings = dict(network=t1 - t0, postprocess=t2 - t1, total=t2 - t0)
        votes, vote_scores = self.model.votes(out, ranges_c, angles_c)
        spaam = getattr(self.model, "spaam", None)
        attention = spaam.last_attention if spaam is not None and self.backend == "torch" else None
        self.last = dict(votes=votes[0].cpu().numpy(), vote_scores=vote_scores[0].cpu().numpy(),
                         assignment=det["assignment"], centre_index=self.centre_index.cpu().numpy(),
                         attention=None if attention is None else attention[0].cpu().numpy(),
                         window=getattr(spaam, "window", None))
        return det["centers"], det["scores"]
