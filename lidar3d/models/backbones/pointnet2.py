"""PointNet++ backbone: set abstraction (SSG or MSG) down, feature propagation back up.

Set abstraction (SA) level: farthest point sampling picks ``num_points`` centres, a ball query of
each ``radius`` groups up to ``num_samples`` neighbours, a shared MLP (1x1 conv + BN + ReLU) runs on
(relative xyz / radius, features) and a max pool over the group gives the centre's feature. With
several radii per level (multi-scale grouping, MSG) the per-radius features are concatenated.
Feature propagation (FP) level: inverse-distance three-NN interpolation of the coarse features onto
the finer points, concatenated with the finer level's skip features, then a shared MLP.

Everything runs on packed points (``xyz [N, 3]`` with a per-point sample id ``batch [N]``), so samples
of different sizes share one pass. Outputs follow MMDetection3D's names so VoteNet/3DETR-style users find ``sa_xyz``, ``sa_features`` and
``sa_indices`` (indices into the input points), and segmentation reads ``fp_features[-1]``.
"""
from __future__ import annotations

from typing import Dict, List, Optional, Sequence

import torch
from torch import nn

from ...registry import BACKBONES
from ...ops import ball_query, farthest_point_sample, group_points
from ...ops import three_nn_interpolate


class SharedMLP(nn.Module):
    """Linear + BN + ReLU per layer on the last axis of ``[..., C]`` (a 1x1 conv over points/groups)."""

    def __init__(self, channels: Sequence[int]):
        super().__init__()
        layers = []
        for cin, cout in zip(channels[:-1], channels[1:]):
            layers += [nn.Linear(cin, cout, bias=False), nn.BatchNorm1d(cout), nn.ReLU(inplace=True)]
        self.layers = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        shape = x.shape
        if x.numel() == 0:
            return x.new_zeros(shape[:-1] + (self.layers[-3].out_features,)) + 0.0 * self.layers[0].weight.sum()
        return self.layers(x.reshape(-1, shape[-1])).reshape(shape[:-1] + (-1,))


class SetAbstraction(nn.Module):
    """One SA level on packed points.

    ``(xyz [N, 3], feats [N, C] or None, batch [N], counts [B]) -> (centre rows [S], feats [S, C'])``:
    ``num_points`` centres per non-empty sample (FPS; a sample with fewer points repeats its first
    one), or with ``num_points=None`` one centre at the origin per sample grouping all its points.
    ``radii``, ``num_samples`` and ``mlp_channels`` have one entry per scale (MSG when longer than one).
    """

    def __init__(self, in_channels: int, num_points: Optional[int], radii: Sequence[float],
                 num_samples: Sequence[int], mlp_channels: Sequence[Sequence[int]], use_xyz: bool = True,
                 normalize_xyz: bool = True):
        super().__init__()
        if not (len(radii) == len(num_samples) == len(mlp_channels)):
            raise ValueError(f"SetAbstraction: radii {list(radii)}, num_samples {list(num_samples)} and "
                             f"mlp_channels must have one entry per scale")
        self.num_points = num_points
        self.radii = [float(r) for r in radii]
        self.num_samples = [int(k) for k in num_samples]
        self.use_xyz = use_xyz
        self.normalize_xyz = normalize_xyz
        cin = in_channels + (3 if use_xyz else 0)
        if cin == 0:
            raise ValueError("SetAbstraction: no input channels (no features and use_xyz=False)")
        self.mlps = nn.ModuleList(SharedMLP([cin] + list(ch)) for ch in mlp_channels)
        self.out_channels = sum(ch[-1] for ch in mlp_channels)

    def forward(self, xyz, feats, batch, counts):
        if self.num_points is None:
            raise RuntimeError("use GlobalSetAbstraction for num_points=None")
        want = torch.where(counts > 0, torch.full_like(counts, self.num_points), torch.zeros_like(counts))
        centres = farthest_point_sample(xyz, batch, want)
        new_xyz, new_batch = xyz[centres], batch[centres]
        outs = []
        for radius, k, mlp in zip(self.radii, self.num_samples, self.mlps):
            group = ball_query(new_xyz, xyz, radius, k, new_batch, batch)  # [S, k]; centre is inside
            parts = []
            if self.use_xyz:
                rel = group_points(xyz, group) - new_xyz[:, None, :]
                parts.append(rel / radius if self.normalize_xyz else rel)
            if feats is not None:
                parts.append(group_points(feats, group))
            outs.append(mlp(torch.cat(parts, -1)).max(dim=1).values)  # [S, C']
        return centres, torch.cat(outs, -1)


class FeaturePropagation(nn.Module):
    """Interpolate coarse features at the finer points (inverse-distance weights of the three nearest
    coarse points of the same sample), concatenate the finer level's skip features, shared MLP."""

    def __init__(self, in_channels: int, mlp_channels: Sequence[int]):
        super().__init__()
        self.mlp = SharedMLP([in_channels] + list(mlp_channels))
        self.out_channels = mlp_channels[-1]

    def forward(self, xyz, batch, skip, coarse_xyz, coarse_batch, coarse_feats):
        up = three_nn_interpolate(xyz, coarse_xyz, coarse_feats, batch, coarse_batch)
        return self.mlp(up if skip is None else torch.cat([up, skip], -1))


@BACKBONES.register()
class PointNet2(nn.Module):
    """PointNet++ (SSG when each level has one radius, MSG when a level lists several).

    Args:
        in_channels: point columns incl. x, y, z (features are the columns after xyz).
        num_points: FPS centres per sample at each SA level.
        radii, num_samples, sa_channels: per level; a level's entry is a number / one MLP (SSG) or a
            list with one per scale (MSG), e.g. ``radii=((0.1, 0.2), ...)``, ``sa_channels=(((32, 64),
            (64, 64)), ...)``.
        fp_channels: MLP widths of the FP levels, coarsest first; ``len(fp_channels) == len(num_points)``
            propagates back to the input points (segmentation), fewer stops at a sampled level (detection).
    """

    input_type = "points"

    def __init__(self, in_channels: int = 3, num_points: Sequence[int] = (1024, 256, 64, 16),
                 radii: Sequence = (0.1, 0.2, 0.4, 0.8), num_samples: Sequence = (32, 32, 32, 32),
                 sa_channels: Sequence = ((32, 32, 64), (64, 64, 128), (128, 128, 256), (256, 256, 512)),
                 fp_channels: Sequence = ((256, 256), (256, 256), (256, 128), (128, 128, 128)),
                 use_xyz: bool = True, normalize_xyz: bool = True):
        super().__init__()
        if in_channels < 3:
            raise ValueError(f"PointNet2: in_channels counts x, y, z and must be >= 3, got {in_channels}")
        levels = len(num_points)
        if not (len(radii) == len(num_samples) == len(sa_channels) == levels):
            raise ValueError("PointNet2: num_points, radii, num_samples and sa_channels need one entry per level")
        if len(fp_channels) > levels:
            raise ValueError(f"PointNet2: {len(fp_channels)} FP levels for {levels} SA levels")
        as_list = lambda v: list(v) if isinstance(v, (list, tuple)) else [v]  # noqa: E731
        self.sa = nn.ModuleList()
        skip_channels = [in_channels - 3]
        c = in_channels - 3
        for npoint, r, k, ch in zip(num_points, radii, num_samples, sa_channels):
            r, k = as_list(r), as_list(k)
            ch = [list(ch)] if not isinstance(ch[0], (list, tuple)) else [list(x) for x in ch]
            if not (len(r) == len(k) == len(ch)):
                raise ValueError(f"PointNet2: level with radii {r}, num_samples {k} and {len(ch)} MLPs")
            sa = SetAbstraction(c, int(npoint), r, k, ch, use_xyz=use_xyz, normalize_xyz=normalize_xyz)
            self.sa.append(sa)
            c = sa.out_channels
            skip_channels.append(c)
        self.fp = nn.ModuleList()
        for i, ch in enumerate(fp_channels):
            fp = FeaturePropagation(c + skip_channels[levels - 1 - i], ch)
            self.fp.append(fp)
            c = fp.out_channels
        self.num_points = [int(n) for n in num_points]
        self.out_channels = c
        self.sa_out_channels = skip_channels[1:]

    def forward_packed(self, xyz: torch.Tensor, feats: Optional[torch.Tensor], batch: torch.Tensor,
                       batch_size: int) -> Dict[str, List[torch.Tensor]]:
        """Packed outputs, level 0 = input points: ``sa_xyz[i] [S_i, 3]``, ``sa_features[i] [S_i, C_i]``
        (level 0: ``feats`` or None), ``sa_batch[i] [S_i]``, ``sa_indices[i]`` (rows of the input), and
        ``fp_*`` likewise for each FP level, finest last."""
        counts = torch.bincount(batch, minlength=batch_size)[:batch_size]
        rows = torch.arange(xyz.shape[0], device=xyz.device)
        sa_xyz, sa_feats, sa_batch, sa_idx = [xyz], [feats], [batch], [rows]
        for sa in self.sa:
            centres, new_feats = sa(sa_xyz[-1], sa_feats[-1], sa_batch[-1], counts)
            sa_xyz.append(sa_xyz[-1][centres])
            sa_batch.append(sa_batch[-1][centres])
            sa_idx.append(sa_idx[-1][centres])
            sa_feats.append(new_feats)
            counts = torch.where(counts > 0, torch.full_like(counts, sa.num_points), counts)
        fp_xyz, fp_feats, fp_batch, fp_idx = [sa_xyz[-1]], [sa_feats[-1]], [sa_batch[-1]], [sa_idx[-1]]
        levels = len(self.sa)
        for i, fp in enumerate(self.fp):
            j = levels - 1 - i
            fp_feats.append(fp(sa_xyz[j], sa_batch[j], sa_feats[j], fp_xyz[-1], fp_batch[-1], fp_feats[-1]))
            fp_xyz.append(sa_xyz[j])
            fp_batch.append(sa_batch[j])
            fp_idx.append(sa_idx[j])
        return dict(sa_xyz=sa_xyz, sa_features=sa_feats, sa_batch=sa_batch, sa_indices=sa_idx,
                    fp_xyz=fp_xyz, fp_features=fp_feats, fp_batch=fp_batch, fp_indices=fp_idx)

    def forward(self, xyz: torch.Tensor, features: Optional[torch.Tensor] = None) -> Dict[str, List[torch.Tensor]]:
        """Batched API (MMDetection3D layout) for ``xyz [B, N, 3]``, ``features [B, N, C]`` or None.

        Returns lists (level 0 = input): ``sa_xyz[i] [B, N_i, 3]``, ``sa_features[i] [B, C_i, N_i]``,
        ``sa_indices[i] int64 [B, N_i]`` (point index within the sample), and ``fp_xyz``,
        ``fp_features``, ``fp_indices`` for each FP level, finest last.
        """
        if xyz.dim() != 3 or xyz.shape[-1] != 3:
            raise ValueError(f"PointNet2.forward expects xyz [B, N, 3], got {tuple(xyz.shape)}")
        B, N, _ = xyz.shape
        batch = torch.arange(B, device=xyz.device).repeat_interleave(N)
        feats = None if features is None or features.shape[-1] == 0 else features.reshape(B * N, -1)
        out = self.forward_packed(xyz.reshape(B * N, 3), feats, batch, B)
        res = {}
        for stage in ("sa", "fp"):
            xs, fs, idx = out[f"{stage}_xyz"], out[f"{stage}_features"], out[f"{stage}_indices"]
            res[f"{stage}_xyz"] = [x.reshape(B, -1, 3) for x in xs]
            res[f"{stage}_features"] = [None if f is None else f.reshape(B, -1, f.shape[-1]).transpose(1, 2)
                                        for f in fs]
            res[f"{stage}_indices"] = [(i - batch[i] * N).reshape(B, -1) for i in idx]
        return res

    def forward_points(self, points: torch.Tensor, batch_size: int) -> torch.Tensor:
        """Per-point features ``[N, out_channels]`` for collated ``points [N, 4 + C]`` (segmentation)."""
        if len(self.fp) != len(self.sa):
            raise RuntimeError("PointNet2.forward_points needs len(fp_channels) == len(num_points)")
        feats = points[:, 4:] if points.shape[1] > 4 else None
        out = self.forward_packed(points[:, 1:4].contiguous(), feats, points[:, 0].long(), batch_size)
        return out["fp_features"][-1]
