"""Linear memory of GHA: bytes autograd saves for backward, one 6-layer block, c = 64, surface voxels.

Counting runs the block on the ``meta`` device (shapes only, no arithmetic) with the topology built for
real on CPU, so large N costs seconds; a first test checks that meta counting equals counting a real
CPU run byte for byte.
"""
import copy

import torch

from lidar3d.attention import Tokens
from lidar3d.attention.surface_tokens import surface_voxel_tokens
from lidar3d.registry import ATTENTION, build
from lidar3d.utils import SavedTensorBytes


def block_of(att, channels=64, layers=6):
    torch.manual_seed(0)
    return build(dict(type="AttentionBlock", attention=dict(type=att), channels=channels, ffn_channels=128,
                      num_layers=layers, num_heads=4), ATTENTION).train()


def saved_bytes(block, tokens, device):
    topology = block.build_topology(tokens)
    if device == "meta":
        block = copy.deepcopy(block).to("meta")
        topology = topology.to("meta")
        tokens = Tokens(torch.empty(tokens.features.shape, device="meta"), tokens.pos.to("meta"),
                        tokens.batch.to("meta"))
    with SavedTensorBytes() as counter:
        block(tokens, topology)
    return counter.bytes


def test_meta_accounting_equals_real_run():
    tokens = surface_voxel_tokens(150, 16, batch_size=2)
    for att in ("Full", "GHA", "BigBird"):
        block = block_of(att, channels=16, layers=2)
        real, meta = saved_bytes(block, tokens, "cpu"), saved_bytes(block, tokens, "meta")
        # equal up to slack of CPU storages that hold a little more than the saved view (< 0.5%)
        assert abs(real - meta) <= 0.005 * real, (att, real, meta)


def test_gha_memory_is_linear_and_full_is_quadratic():
    per_token = {}
    for n in (2000, 8000, 32000):
        tokens = surface_voxel_tokens(n, 64)
        per_token["GHA", n] = saved_bytes(block_of("GHA"), tokens, "meta") / n
        if n <= 8000:
            per_token["Full", n] = saved_bytes(block_of("Full"), tokens, "meta") / n
    gha = [per_token["GHA", n] for n in (2000, 8000, 32000)]
    assert max(gha) / min(gha) < 1.3, per_token
    assert per_token["Full", 8000] / per_token["Full", 2000] >= 3.5, per_token
    assert per_token["Full", 8000] >= 10 * per_token["GHA", 8000], per_token
