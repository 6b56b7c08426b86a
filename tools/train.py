#!/usr/bin/env python
"""Train a model from a config.

    python tools/train.py CONFIG [--work-dir DIR] [--cfg-options k=v ...] [--resume [CKPT]]
                                 [--load-from CKPT] [--seed N] [--device cuda|cpu] [--threads N] [--amp]
    torchrun --nproc_per_node=N tools/train.py CONFIG --launcher pytorch ...   # DistributedDataParallel

``--resume`` alone continues from ``WORK_DIR/latest.pth`` (starting fresh if there is none);
``--resume PATH`` from that checkpoint. ``--load-from`` loads model weights only.
Ctrl-C (SIGINT) or SIGTERM stops after the iteration in progress, writes ``latest.pth`` and exits
with 130 / 143; a second one stops at once.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


from lidar3d.engine.launch import add_launch_arguments, apply_launch_arguments  # noqa: E402


def parse_args(argv=None):
    p = argparse.ArgumentParser(description="Train a lidar3d model from a config file.")
    p.add_argument("config", help="config file (.py or .yaml)")
    p.add_argument("--work-dir", help="where checkpoints and logs go (default: cfg.work_dir or work_dirs/<config name>)")
    p.add_argument("--cfg-options", nargs="+", default=[], metavar="KEY=VALUE",
                   help="override config keys, e.g. optimizer.lr=1e-3 train_cfg.max_epochs=2")
    p.add_argument("--resume", nargs="?", const="auto", default=None, metavar="CKPT",
                   help="resume from CKPT, or from WORK_DIR/latest.pth when no path is given")
    p.add_argument("--load-from", help="initialise the model from this checkpoint (weights only)")
    p.add_argument("--seed", type=int, help="random seed (overrides cfg.seed)")
    p.add_argument("--deterministic", action="store_true", help="ask torch for deterministic kernels")
    p.add_argument("--device", help="cuda, cuda:K or cpu (default: cuda when available)")
    add_launch_arguments(p)
    return p.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    from lidar3d.config import Config
    from lidar3d.engine import Runner, TrainingInterrupted

    cfg = Config.fromfile(args.config)
    cfg.merge_from_dotlist(args.cfg_options)
    if args.work_dir:
        cfg.work_dir = args.work_dir
    elif not cfg.get("work_dir"):
        cfg.work_dir = os.path.join("work_dirs", os.path.splitext(os.path.basename(args.config))[0])
    if args.resume:
        cfg.resume = True if args.resume == "auto" else args.resume
    if args.load_from:
        cfg.load_from = args.load_from
    if args.seed is not None:
        cfg.seed = args.seed
    if args.deterministic:
        cfg.deterministic = True
    apply_launch_arguments(args, cfg)
    runner = Runner.from_cfg(cfg, device=args.device)
    try:
        runner.train()
    except TrainingInterrupted as stop:
        sys.exit(128 + stop.signum)  # the shell's code for a process ended by that signal
    if runner.last_metrics:
        runner.log("final validation: " + ", ".join(f"{k}={v:.4f}" for k, v in runner.last_metrics.items()))


if __name__ == "__main__":
    main()
