"""ONNX export of the 2D-laser detectors' networks, and a streaming runner on onnxruntime.

The exported graph is the network only; cutouts (cheap gathers) and post-processing stay on the
host, so the graph has no data-dependent control flow:

* DROW (T scans): ``cutouts [T, N, M]`` -> ``cls_logits [N]``, ``offsets [N, 2]``;
* DR-SPAAM: ``cutouts [N, M]``, ``template [N, L, C]``, ``is_first [1]`` (1.0 on the first scan of a
  sequence, when the template input is ignored) -> ``cls_logits``, ``offsets``, ``new_template``.
  The template is explicit state: feed each call's ``new_template`` into the next call.

N (the number of centre beams) is a dynamic axis, so one file serves any scan length. The SPAAM
window wraps around only for 360° scans; that choice (``circular``) is fixed when exporting.
``onnx`` and ``onnxruntime`` are imported only inside the functions that need them.
"""
from __future__ import annotations

import copy
import os
import tempfile
import warnings
from typing import Dict, Optional, Tuple

import numpy as np
import torch
import torch.nn as nn


class Lidar2DNetwork(nn.Module):
    """The deployable network of a DROW / DR-SPAAM model (inputs and outputs in the module docstring)."""

    def __init__(self, model: nn.Module, circular: bool = False):
        super().__init__()
        self.model = model.eval()
        self.circular = circular
        self.is_spaam = hasattr(model, "spaam")

    def forward(self, cutouts: torch.Tensor, template: Optional[torch.Tensor] = None,
                is_first: Optional[torch.Tensor] = None):
        net = self.model.net
        if not self.is_spaam:
            feats = net.stage_a(cutouts).sum(0)                                 # [N, L, C]
            out = net.heads(net.stage_b(feats))
            return out["cls_logits"], out["offsets"]
        feat = net.stage_a(cutouts)[None]                                       # [1, N, L, C]
        fused, memory = self.model.spaam(feat, template[None], circular=self.circular)
        first = is_first.reshape(1, 1, 1, 1) > 0.5
        fused = torch.where(first, feat, fused)
        memory = torch.where(first, feat, memory)
        out = net.heads(net.stage_b(fused[0]))
        return out["cls_logits"], out["offsets"], memory[0]


def example_inputs(model: nn.Module, num_centres: int = 450) -> Tuple[torch.Tensor, ...]:
    """Inputs of the right shapes for tracing ``Lidar2DNetwork(model)``."""
    m = model.cutout_cfg["num_points"]
    if hasattr(model, "spaam"):
        length, channels = model.net.feature_shape
        return (torch.rand(num_centres, m) * 2 - 1, torch.randn(num_centres, length, channels), torch.zeros(1))
    return (torch.rand(model.num_frames, num_centres, m) * 2 - 1,)


def export_lidar2d_onnx(model: nn.Module, path: str, num_centres: int = 450, circular: bool = False,
                        opset: int = 17) -> str:
    """Write the network of ``model`` to ``path`` (ONNX, dynamic number of centres); returns ``path``."""
    model = copy.deepcopy(model).cpu().eval()  # the exporter toggles modes: never touch the caller's model
    wrapper = Lidar2DNetwork(model, circular).eval()
    inputs = example_inputs(model, num_centres)
    if hasattr(model, "spaam"):
        names, outputs = ["cutouts", "template", "is_first"], ["cls_logits", "offsets", "new_template"]
        axes = dict(cutouts={0: "N"}, template={0: "N"}, cls_logits={0: "N"}, offsets={0: "N"},
                    new_template={0: "N"})
    else:
        names, outputs = ["cutouts"], ["cls_logits", "offsets"]
        axes = dict(cutouts={1: "N"}, cls_logits={0: "N"}, offsets={0: "N"})
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # tracer notes about shape checks that are constant per export
        torch.onnx.export(wrapper, inputs, path, input_names=names, output_names=outputs, dynamic_axes=axes,
                          opset_version=opset, dynamo=False, do_constant_folding=True)
    return path


def make_session(path: str, threads: Optional[int] = None):
    """An onnxruntime CPU session for ``path`` with ``threads`` intra-op threads (default: torch's)."""
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = int(threads or torch.get_num_threads())
    opts.inter_op_num_threads = 1
    opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    return ort.InferenceSession(path, sess_options=opts, providers=["CPUExecutionProvider"])


class OnnxStreamer:
    """Runs a model's exported network one scan at a time, keeping the state on the host.

    ``step(scan [1, P], angles [P], centre_index [1, N])`` returns the same dict as ``model.step``
    (torch tensors on the scan's device). Without ``onnx_path`` the network is exported to a
    temporary file on first use (once per ``circular`` setting).
    """

    def __init__(self, model: nn.Module, onnx_path: Optional[str] = None, threads: Optional[int] = None):
        self.model = model
        self.onnx_path = onnx_path
        self.threads = threads
        self.sessions: Dict[bool, object] = {}
        self._tmp = None
        self.reset()

    def reset(self) -> None:
        self.template: Optional[np.ndarray] = None
        self.past: Optional[torch.Tensor] = None

    def session(self, circular: bool):
        if circular not in self.sessions:
            path = self.onnx_path
            if path is None or circular:
                self._tmp = self._tmp or tempfile.mkdtemp(prefix="lidar3d_onnx_")
                path = os.path.join(self._tmp, f"net_circular{int(circular)}.onnx")
                export_lidar2d_onnx(self.model, path, circular=circular)
            self.sessions[circular] = make_session(path, self.threads)
        return self.sessions[circular]

    def step(self, scan: torch.Tensor, angles: torch.Tensor, centre_index: torch.Tensor) -> Dict[str, torch.Tensor]:
        model = self.model
        device = scan.device
        if hasattr(model, "spaam"):
            circular = model.is_circular(angles, centre_index)
            ranges = torch.gather(scan, 1, centre_index)
            cut = model.cutouts(scan, angles, centre_index, ranges)[0].cpu().numpy()
            first = self.template is None or self.template.shape[0] != cut.shape[0]
            if first:
                length, channels = model.net.feature_shape
                self.template = np.zeros((cut.shape[0], length, channels), dtype=np.float32)
            logits, offsets, self.template = self.session(circular).run(
                None, dict(cutouts=cut, template=self.template,
                           is_first=np.array([1.0 if first else 0.0], dtype=np.float32)))
        else:
            scans = scan[:, None] if self.past is None or model.num_frames == 1 else torch.cat([self.past, scan[:, None]], 1)
            self.past = scans[:, -(model.num_frames - 1):] if model.num_frames > 1 else None
            window = model._window(scans)
            current = torch.gather(window[:, -1], 1, centre_index)
            t = window.shape[1]
            cut = model.cutouts(window, angles, centre_index[:, None].expand(-1, t, -1),
                                current[:, None].expand(-1, t, -1))[0].cpu().numpy()
            logits, offsets = self.session(False).run(None, dict(cutouts=cut))
        return dict(cls_logits=torch.from_numpy(logits)[None].to(device),
                    offsets=torch.from_numpy(offsets)[None].to(device))
