"""Positional embeddings for attention: random Fourier features (relative or absolute), learned MLP, none.

Every embedding has two steps so that positions are encoded once per block and hierarchy level while
q and k change every layer:

    code = pe.encode(pos [N, 3])                 # per level, once per block forward
    q2, k2 = pe.apply(q [N, H, d], k [N, H, d], code)

and attention logits are ``scale * q2_i . k2_j`` with ``scale = 1/sqrt(d)``.

Relative Fourier (eq. 7.12): ``q_i . (k_j + gamma(p_i - p_j))`` with
``gamma(p) = [cos(2 pi b_f.p), sin(2 pi b_f.p)]_f`` (eq. 7.11, ``b_f ~ N(0, sigma^2 I)``, one pair of
channels per frequency, ``m = num_freqs`` frequencies (default ``C/2``) split evenly over heads; with
fewer than ``C/2`` the remaining channels of each head carry no position). Writing ``a_i = 2 pi B p_i``,
the angle-difference identities give exactly

    q_i . gamma(p_i - p_j) = rot(q_i, a_i) . gamma(p_j),
    rot(q, a) = (q_c cos a + q_s sin a,  q_c sin a - q_s cos a)   per (cos, sin) channel pair,

so the pairwise term needs no ``[N, K, C]`` tensor: ``q2 = [q, rot(q, a)]`` and ``k2 = [k, gamma(p)]``
(head dim ``d + 2m/H``), and any attention (full, windowed, hierarchical) computes eq. 7.12 exactly.

Absolute Fourier (eq. 7.13): ``(q_i + gamma(p_i)) . (k_j + gamma(p_j))``. MLP: the same with a learned
two-layer MLP of the position instead of ``gamma``.
"""
from __future__ import annotations

import math

import torch
from torch import nn

from lidar3d.registry import ATTENTION


class _PosEmbed(nn.Module):
    """Interface; ``channels`` and ``num_heads`` are passed by the block that builds it."""

    head_dim_factor = 1  # logits' head dim is (factor * d); relative Fourier doubles it

    def encode(self, pos: torch.Tensor):
        raise NotImplementedError

    def apply(self, q: torch.Tensor, k: torch.Tensor, code):
        raise NotImplementedError


def _check_split(channels: int, num_heads: int, name: str) -> int:
    if channels % num_heads:
        raise ValueError(f"{name}: channels={channels} must be divisible by num_heads={num_heads}")
    d = channels // num_heads
    return d


class _FourierBase(_PosEmbed):

    def __init__(self, channels: int, num_heads: int, num_freqs: int = None, sigma: float = 1.0,
                 seed: int = None):
        super().__init__()
        name = type(self).__name__
        d = _check_split(channels, num_heads, name)
        num_freqs = channels // 2 if num_freqs is None else int(num_freqs)
        if num_freqs <= 0 or 2 * num_freqs > channels or num_freqs % num_heads:
            raise ValueError(f"{name}: num_freqs={num_freqs} must be positive, at most channels/2="
                             f"{channels // 2} and divisible by num_heads={num_heads}")
        if d % 2:
            raise ValueError(f"{name}: head dim {d} must be even (cos/sin pairs)")
        gen = None
        if seed is not None:
            gen = torch.Generator().manual_seed(int(seed))
        # b ~ N(0, sigma^2): [H, m/H, 3] frequencies in cycles per metre, fixed at initialisation.
        # Each head's first 2m/H channels meet the embedding; the rest stay position-free.
        b = torch.randn(num_heads, num_freqs // num_heads, 3, generator=gen) * float(sigma)
        self.register_buffer("freqs", b)
        self.channels, self.num_heads, self.num_freqs, self.sigma = channels, num_heads, num_freqs, sigma

    def angles(self, pos: torch.Tensor) -> torch.Tensor:
        """``2 pi b . p`` ``[N, H, d/2]`` (computed in float32 at least, for accuracy at large ``p``)."""
        dt = torch.promote_types(pos.dtype, torch.float32)
        return (2 * math.pi) * torch.einsum("nc,hfc->nhf", pos.to(dt), self.freqs.to(dt))

    @staticmethod
    def gamma(cos: torch.Tensor, sin: torch.Tensor) -> torch.Tensor:
        """Interleave ``[..., d/2]`` cos and sin into ``[..., d]`` (cos_1, sin_1, cos_2, sin_2, ...)."""
        return torch.stack([cos, sin], -1).flatten(-2)

    def extra_repr(self) -> str:
        return (f"channels={self.channels}, num_heads={self.num_heads}, num_freqs={self.num_freqs}, "
                f"sigma={self.sigma}")

    def pad(self, g: torch.Tensor, d: int) -> torch.Tensor:
        """Zero-pad ``[N, H, 2f]`` to the head dim ``d``."""
        return g if g.shape[-1] == d else torch.nn.functional.pad(g, (0, d - g.shape[-1]))


@ATTENTION.register()
class FourierRelative(_FourierBase):
    """Relative random Fourier embedding, eq. 7.12 (the thesis's default)."""

    head_dim_factor = 2

    def encode(self, pos):
        a = self.angles(pos)
        return torch.cos(a), torch.sin(a)

    def apply(self, q, k, code):
        cos, sin = (c.to(q.dtype) for c in code)
        f = cos.shape[-1]
        qc, qs = q[..., 0:2 * f:2], q[..., 1:2 * f:2]
        rot = self.gamma(qc * cos + qs * sin, qc * sin - qs * cos)
        return torch.cat([q, rot], -1), torch.cat([k, self.gamma(cos, sin).to(k.dtype)], -1)


@ATTENTION.register()
class FourierAbsolute(_FourierBase):
    """Absolute random Fourier embedding, eq. 7.13."""

    def encode(self, pos):
        a = self.angles(pos)
        return self.gamma(torch.cos(a), torch.sin(a))

    def apply(self, q, k, code):
        g = self.pad(code.to(q.dtype), q.shape[-1])
        return q + g, k + g


@ATTENTION.register(name="MLP")
class MLPPosEmbed(_PosEmbed):
    """Learned absolute embedding: ``Linear(3, hidden) -> ReLU -> Linear(hidden, C)`` added to q and k."""

    def __init__(self, channels: int, num_heads: int, hidden_channels: int = None):
        super().__init__()
        _check_split(channels, num_heads, "MLP")
        hidden = hidden_channels or channels
        self.mlp = nn.Sequential(nn.Linear(3, hidden), nn.ReLU(inplace=True), nn.Linear(hidden, channels))
        self.num_heads = num_heads

    def encode(self, pos):
        w = self.mlp[0].weight
        e = self.mlp(pos.to(w.dtype))
        return e.reshape(pos.shape[0], self.num_heads, -1)

    def apply(self, q, k, code):
        g = code.to(q.dtype)
        return q + g, k + g


@ATTENTION.register(name="None")
class NoPosEmbed(_PosEmbed):
    """No positional information (``pos_embed=None`` or ``dict(type='None')``)."""

    def __init__(self, channels: int = 0, num_heads: int = 1):
        super().__init__()

    def encode(self, pos):
        return None

    def apply(self, q, k, code):
        return q, k
