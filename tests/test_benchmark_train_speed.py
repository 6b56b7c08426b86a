"""The training-speed benchmark times training steps of a config with AMP off and on, and rejects bad settings."""
import pytest
import torch

from _benchmark_args import load, parse

train_speed = load("train_speed")

SMALL = ["train_dataloader.batch_size=2", "train_dataloader.dataset.num_samples=3",
         "train_dataloader.dataset.num_points=3000", "train_dataloader.dataset.cache_samples=False"]


@pytest.mark.parametrize("amp", [False, True])
def test_time_config_times_training_steps_and_reports_the_autocast_used(amp):
    row = train_speed.time_config("configs/minkunet/minkunet14_simrooms_10cm_cpu.py", amp, iters=1, warmup=1,
                                  device=torch.device("cpu"), overrides=SMALL)
    assert row["config"] == "minkunet14_simrooms_10cm_cpu.py" and row["amp"] == ("on" if amp else "off")
    assert row["batch"] == 2 and row["s/iter"] > 0 and row["saved MB"] > 1 and row["CUDA peak MB"] is None and 2.5 < row["params_M"] < 3.5
    assert row["autocast"] in (("bfloat16", "off") if amp else ("off",))


def test_every_default_config_exists_and_a_bad_amp_setting_is_an_error():
    import os
    assert all(os.path.exists(os.path.join(train_speed.REPO, c)) for c in train_speed.CONFIGS)
    args = parse(train_speed, ["--configs", "configs/minkunet/minkunet14_simrooms_10cm_cpu.py", "--amp", "fast"])
    with pytest.raises(SystemExit, match="off and/or on"):
        train_speed.run(args)
