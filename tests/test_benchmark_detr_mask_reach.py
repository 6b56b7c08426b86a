"""3DETR-m mask reach: per token, the other tokens of its room within each masked layer's radius."""
import os

import pytest
import torch

from _benchmark_args import load, parse

mask_reach = load("detr_mask_reach")
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_reach_counts_other_tokens_of_the_same_room_within_the_radius():
    pos = torch.tensor([[0.0, 0, 0], [0.1, 0, 0], [1.0, 0, 0], [0.05, 0, 0]])
    groups = [torch.tensor([0, 1, 2]), torch.tensor([3])]      # token 3 sits near 0 and 1 but in another room
    out = mask_reach.layer_reach(pos, groups, radius=0.15)
    assert out["reach"] == [1, 1, 0, 0]
    assert out["tokens"] == [3, 1]
    assert out["nearest"][:3] == pytest.approx([0.1, 0.1, 0.9])
    assert out["nearest"][3] == float("inf")                   # alone in its room


def test_the_cpu_3detr_m_layers_match_a_direct_count_on_the_encoder_output():
    from lidar3d.config import Config
    from lidar3d.datasets.collate import collate
    from lidar3d.registry import DATASETS, MODELS, build

    cfg = Config.fromfile(os.path.join(REPO, "configs/3detr/3detr_m_simrooms_cpu.py")).to_dict()
    sample = build(cfg["val_dataloader"]["dataset"], DATASETS)[0]
    torch.manual_seed(0)
    model = build(cfg["model"], MODELS)
    layers = mask_reach.mask_reach(model, [sample])
    assert [(r["layer"], r["radius"], r["tokens"]) for r in layers] == [(1, 0.16, [512]), (2, 0.64, [256]),
                                                                       (3, 1.44, [256])]
    xyz, _ = model.encode(collate([sample]))                   # the pooled tokens layers 2 and 3 attend over
    direct = (torch.cdist(xyz[0], xyz[0]) <= 1.44).sum(1) - 1
    assert layers[2]["reach"] == direct.tolist()
    rows = mask_reach.summary_rows("3detr_m_simrooms_cpu.py", layers)
    assert rows[2]["mean tokens in reach"] == pytest.approx(direct.float().mean().item())
    assert rows[0]["mean tokens in reach"] <= rows[1]["mean tokens in reach"] <= rows[2]["mean tokens in reach"]


def test_a_model_without_full_attention_is_refused():
    with pytest.raises(SystemExit, match="no Full attention"):
        mask_reach.mask_reach(torch.nn.Linear(2, 2), [])


def test_options_parse():
    args = parse(mask_reach, ["--rooms", "2", "--split", "test"])
    assert args.rooms == 2 and args.split == "test" and args.configs.count(",") == 2
