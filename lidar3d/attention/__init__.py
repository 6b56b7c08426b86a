"""Attention blocks on token sets: Full, Local, BigBird, GHA (voxel and point), positional embeddings.

See docs/attention.md for how to put a block into a network.
"""
from .tokens import Tokens  # noqa: F401
from .positional_embedding import FourierAbsolute, FourierRelative, MLPPosEmbed, NoPosEmbed  # noqa: F401
from .full_attention import FullAttention  # noqa: F401
from .gha import GlobalHierarchicalAttention, LocalAttention  # noqa: F401
from .bigbird_attention import BigBirdAttention  # noqa: F401
from .attention_block import AttentionBlock, AttentionLayer  # noqa: F401
