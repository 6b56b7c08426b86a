"""DR-SPAAM (thesis chapter 4): DROW's first stages, SPAAM temporal fusion, DROW's later stages.

Training and batch evaluation run the last ``num_frames`` scans of each sample (10 in the thesis)
through the first stages, fold them into the template oldest first, and classify the last scan.
``grad_frames`` (optional) limits back-propagation to the most recent scans to save CPU time; the
older ones still build the template. Streaming keeps the template as the state between scans.
Ablations: ``spatial_attention=False`` (DR-AM), ``auto_regressive=False`` (DR-SPA).
"""
from __future__ import annotations

from typing import Optional

import torch

from ...registry import MODELS
from .base import Laser2DDetector
from .spaam import SPAAM


@MODELS.register()
class DRSPAAM(Laser2DDetector):
    """DR-SPAAM person detector. ``window`` = W, ``alpha`` = update rate; see ``SPAAM``."""

    def __init__(self, window: int = 11, alpha: float = 0.5, embed_channels: int = 64,
                 spatial_attention: bool = True, auto_regressive: bool = True, num_frames: int = 10,
                 grad_frames: Optional[int] = None, **kwargs):
        super().__init__(**kwargs)
        self.num_frames = int(num_frames)
        self.grad_frames = grad_frames
        self.spaam = SPAAM(self.net.feature_shape, window, alpha, embed_channels, spatial_attention,
                           auto_regressive)

    def _fuse_step(self, scan, angles, centre_index, memory, circular):
        ranges = torch.gather(scan, 1, centre_index)
        feat = self.net.stage_a(self.cutouts(scan, angles, centre_index, ranges))   # [B, N, L, C]
        return self.spaam(feat, memory, circular)

    def forward_sequence(self, scans, angles, centre_index):
        scans = scans[:, -self.num_frames:]
        circular = self.is_circular(angles, centre_index)
        t = scans.shape[1]
        no_grad = 0 if self.grad_frames is None or not torch.is_grad_enabled() else max(t - self.grad_frames, 0)
        memory = None
        if no_grad:
            with torch.no_grad():
                for i in range(no_grad):  # the loop is over time, each step vectorised over points
                    _, memory = self._fuse_step(scans[:, i], angles, centre_index, memory, circular)
        fused = None
        for i in range(no_grad, t):
            fused, memory = self._fuse_step(scans[:, i], angles, centre_index, memory, circular)
        return self.net.heads(self.net.stage_b(fused))

    def step(self, scan, angles, centre_index, state=None):
        """Streaming: ``state`` is the SPAAM memory ``[B, N, L, C]`` (None at the start)."""
        circular = self.is_circular(angles, centre_index)
        if state is not None and state.shape[1] != centre_index.shape[-1]:
            raise ValueError(f"the template has {state.shape[1]} points but the scan gives "
                             f"{centre_index.shape[-1]} centres; call reset() when the sensor changes")
        fused, memory = self._fuse_step(scan, angles, centre_index, state, circular)
        return self.net.heads(self.net.stage_b(fused)), memory

    def flops_per_scan(self, angles):
        flops = super().flops_per_scan(angles)
        n = self.num_centres(angles)
        flops["spaam"] = float(self.spaam.flops_per_point() * n)
        return flops
