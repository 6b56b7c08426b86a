"""Distributed: ``torchrun --nproc_per_node=2`` (gloo, CPU) trains to identical weights on both ranks,
equal to one process with the same global batch; evaluation gathers every rank's records."""
import json
import os
import subprocess
import sys

import torch

from _engine_toys import toy_config
from lidar3d.config import Config
from lidar3d.engine.checkpoint import load_checkpoint

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _env():
    return dict(os.environ, PYTHONPATH=os.pathsep.join([os.path.join(REPO, "tests"), REPO]), OMP_NUM_THREADS="1")


def _cfg(work_dir, batch_size):
    return toy_config(
        work_dir,
        train_dataloader=dict(batch_size=batch_size, shuffle=True,
                              dataset=dict(type="ToyRegression", num=30, pipeline=[dict(type="ToyJitter")])),
        val_dataloader=dict(batch_size=4, dataset=dict(type="ToyRegression", num=11, data_seed=1)),
        optimizer=dict(type="SGD", lr=0.05, momentum=0.9),
        train_cfg=dict(by_epoch=False, max_iters=6, val_interval=6),
        default_hooks=dict(logger=dict(type="LoggerHook", interval=1, progress_bar=False),
                           checkpoint=dict(type="CheckpointHook", interval=6)),
        custom_hooks=[dict(type="DumpWeights", out_dir=str(work_dir / "weights"))])


def _val_records(work_dir):
    with open(os.path.join(work_dir, "log.jsonl")) as f:
        return [r for r in map(json.loads, f) if r["mode"] == "val"]


def test_two_gloo_processes_match_one_process(tmp_path):
    Config(_cfg(tmp_path / "ddp", batch_size=2)).dump(str(tmp_path / "ddp.py"))
    Config(_cfg(tmp_path / "single", batch_size=4)).dump(str(tmp_path / "single.py"))
    train = os.path.join(REPO, "tools", "train.py")
    ddp = subprocess.run([sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2",
                          train, str(tmp_path / "ddp.py"), "--device", "cpu"],
                         env=_env(), capture_output=True, text=True, timeout=180)
    assert ddp.returncode == 0, ddp.stderr[-3000:]
    single = subprocess.run([sys.executable, train, str(tmp_path / "single.py"), "--device", "cpu"],
                            env=_env(), capture_output=True, text=True, timeout=120)
    assert single.returncode == 0, single.stderr[-3000:]

    w0 = torch.load(tmp_path / "ddp" / "weights" / "rank0.pt", weights_only=True)
    w1 = torch.load(tmp_path / "ddp" / "weights" / "rank1.pt", weights_only=True)
    ws = torch.load(tmp_path / "single" / "weights" / "rank0.pt", weights_only=True)
    for k in ws:
        assert torch.equal(w0[k], w1[k]), k
        assert torch.allclose(w0[k], ws[k], atol=1e-6, rtol=0), (k, (w0[k] - ws[k]).abs().max())
    ckpt = load_checkpoint(os.path.join(tmp_path, "ddp", "latest.pth"))
    assert ckpt["meta"]["world_size"] == 2 and ckpt["meta"]["iter"] == 6
    # the 11 validation samples are split 6 + 5 over the ranks and gathered: same metric, counted once
    vd, vs = _val_records(tmp_path / "ddp"), _val_records(tmp_path / "single")
    assert vd[-1]["count"] == vs[-1]["count"] == 11
    assert abs(vd[-1]["mse"] - vs[-1]["mse"]) < 1e-5
    # rank 0 alone wrote: one log line per iteration, not two
    with open(tmp_path / "ddp" / "log.jsonl") as f:
        assert [r["iter"] for r in map(json.loads, f) if r["mode"] == "train"] == [1, 2, 3, 4, 5, 6]
