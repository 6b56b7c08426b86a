"""DROW (Beyer et al. 2018, thesis 3.1.3 / 4.3.1-4.3.2): a 1D CNN over cutouts, optionally over T scans.

With ``num_frames = T > 1`` the past T - 1 scans are cut out at the *current* points' locations
(centre angle and range of scan t: fixed-location sampling, no odometry) and their features after
the first stages are summed with the current ones before the later stages (backward-looking fusion).
Fewer than T scans available (start of a stream, short samples): the oldest one is repeated.
"""
from __future__ import annotations

import torch

from ...registry import MODELS
from .base import Laser2DDetector


@MODELS.register()
class DROW(Laser2DDetector):
    """DROW person detector; ``num_frames`` = T (1 or e.g. 5). Other arguments: ``Laser2DDetector``."""

    def __init__(self, num_frames: int = 1, **kwargs):
        super().__init__(**kwargs)
        if num_frames < 1:
            raise ValueError(f"DROW num_frames must be >= 1, got {num_frames}")
        self.num_frames = int(num_frames)

    def _window(self, scans: torch.Tensor) -> torch.Tensor:
        """The last T scans ``[B, T, P]``, repeating the oldest when fewer are given."""
        scans = scans[:, -self.num_frames:]
        missing = self.num_frames - scans.shape[1]
        if missing > 0:
            scans = torch.cat([scans[:, :1].expand(-1, missing, -1), scans], dim=1)
        return scans

    def forward_sequence(self, scans, angles, centre_index):
        scans = self._window(scans)
        current = torch.gather(scans[:, -1], 1, centre_index)                        # [B, N]
        t = scans.shape[1]
        cut = self.cutouts(scans, angles, centre_index[:, None].expand(-1, t, -1),
                           current[:, None].expand(-1, t, -1))                         # [B, T, N, M]
        feats = self.net.stage_a(cut).sum(1)                                           # [B, N, L, C]
        return self.net.heads(self.net.stage_b(feats))

    def step(self, scan, angles, centre_index, state=None):
        """Streaming: ``state`` holds the previous T - 1 scans ``[B, T-1, P]`` (None at the start)."""
        scan = scan.unsqueeze(1)
        scans = scan if state is None or self.num_frames == 1 else torch.cat([state, scan], dim=1)
        out = self.forward_sequence(scans, angles, centre_index)
        new_state = scans[:, -(self.num_frames - 1):] if self.num_frames > 1 else None
        return out, new_state

    def flops_per_scan(self, angles):
        flops = super().flops_per_scan(angles)
        flops["stage_a"] *= self.num_frames
        return flops
