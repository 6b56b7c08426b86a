#!/usr/bin/env python
"""Evaluate a checkpoint on the test split (``test_dataloader``/``test_evaluator``, default: the val ones).

    python tools/test.py CONFIG CHECKPOINT [--cfg-options k=v ...] [--out metrics.json] [--device cpu]
                         [--threads N] [--amp] [--fuse-conv-bn]
    python tools/test.py CONFIG CHECKPOINT --dump DIR          # also write every prediction into DIR
    torchrun --nproc_per_node=N tools/test.py CONFIG CHECKPOINT     # predictions gathered from all ranks

``--fuse-conv-bn`` folds every eval BatchNorm into the dense conv before it
(:func:`lidar3d.models.fuse_conv_bn`): the same predictions, faster on CPU. Prints the metrics as JSON and, with ``--out``, writes them to that file. ``--dump`` adds a
:class:`~lidar3d.evaluation.prediction_dump.PredictionDump` to the test evaluators, which writes each
prediction in its benchmark's result format (KITTI label files, the nuScenes results JSON, DROW /
DR-SPAAM detection files, ScanNet label files, JSON boxes; see that module).
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from lidar3d.utils import strict_json  # noqa: E402


from lidar3d.engine.launch import add_launch_arguments, apply_launch_arguments  # noqa: E402


def parse_args(argv=None):
    p = argparse.ArgumentParser(description="Evaluate a lidar3d checkpoint.")
    p.add_argument("config", help="config file (.py or .yaml)")
    p.add_argument("checkpoint", help="checkpoint file (.pth)")
    p.add_argument("--cfg-options", nargs="+", default=[], metavar="KEY=VALUE", help="override config keys")
    p.add_argument("--out", help="write the metrics as JSON to this file")
    p.add_argument("--dump", metavar="DIR", help="also write every prediction in its benchmark's format into DIR")
    p.add_argument("--work-dir", help="work dir (default: cfg.work_dir or work_dirs/<config name>)")
    p.add_argument("--device", help="cuda, cuda:K or cpu (default: cuda when available)")
    p.add_argument("--fuse-conv-bn", action="store_true",
                   help="fold eval BatchNorm into the dense conv before it (same predictions, faster)")
    add_launch_arguments(p)
    return p.parse_args(argv)


def add_prediction_dump(cfg, out_dir):
    """Append a PredictionDump writing into ``out_dir`` to the config's test evaluators (default: the val ones)."""
    from lidar3d.evaluation.prediction_dump import class_names_from_cfg

    evaluators = cfg.get("test_evaluator") or cfg.get("val_evaluator") or []
    evaluators = list(evaluators) if isinstance(evaluators, (list, tuple)) else [evaluators]
    cfg.test_evaluator = evaluators + [dict(type="PredictionDump", out_dir=out_dir, classes=class_names_from_cfg(cfg))]


def main(argv=None):
    args = parse_args(argv)
    from lidar3d.config import Config
    from lidar3d.engine import Runner
    from lidar3d.utils.dist import is_main_process

    cfg = Config.fromfile(args.config)
    cfg.merge_from_dotlist(args.cfg_options)
    if args.work_dir:
        cfg.work_dir = args.work_dir
    if args.dump:
        add_prediction_dump(cfg, args.dump)
    apply_launch_arguments(args, cfg)
    runner = Runner.from_cfg(cfg, device=args.device)
    checkpoint = args.checkpoint
    if args.fuse_conv_bn:
        from lidar3d.engine.checkpoint import load_model_weights
        from lidar3d.models import fuse_conv_bn

        load_model_weights(runner.raw_model, checkpoint, strict=True)
        folded = fuse_conv_bn(runner.raw_model.eval())
        print(f"--fuse-conv-bn: folded {folded} conv + BatchNorm pairs", file=sys.stderr)
        checkpoint = None
    metrics = runner.test(checkpoint)
    if is_main_process():
        for key in strict_json.non_finite_keys(metrics):
            print(f"note: {key} is not a number (nothing to measure, e.g. a class without ground truth); "
                  f"written as null", file=sys.stderr)
        text = strict_json.dumps(metrics, indent=2)
        print(text)
        if args.out:
            os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
            with open(args.out, "w") as f:
                f.write(text + "\n")
        if args.dump:
            print(f"predictions written to {os.path.abspath(args.dump)}", file=sys.stderr)
    return metrics


if __name__ == "__main__":
    main()
