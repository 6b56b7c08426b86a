#!/usr/bin/env python
"""`make demo`: train the demo config on its embedded synthetic data, evaluate the result, print the metric.

    python tools/demo.py [CONFIG] [--work-dir DIR] [--cfg-options k=v ...] [--device cpu]

CONFIG defaults to :data:`DEMO_CONFIG`; the demo is exactly ``tools/train.py`` followed by
``tools/test.py`` on the best (else latest) checkpoint, so switching the demo is a one-line change.
"""
import argparse
import os
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

from lidar3d.utils import strict_json  # noqa: E402

DEMO_CONFIG = os.path.join(REPO, "configs", "lidar2d", "dr_spaam_rt_sim2d.py")  # the real-time DR-SPAAM preset


def _short(path):
    """``path`` relative to the repository when inside it, else absolute."""
    path = os.path.abspath(path)
    return os.path.relpath(path, REPO) if path.startswith(REPO + os.sep) else path


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("config", nargs="?", default=DEMO_CONFIG, help="config to train and test (default: the demo)")
    p.add_argument("--work-dir", default=os.path.join(REPO, "work_dirs", "demo"))
    p.add_argument("--cfg-options", nargs="+", default=[], metavar="KEY=VALUE")
    p.add_argument("--device", help="cuda or cpu (default: cuda when available)")
    args = p.parse_args(argv)

    from lidar3d.config import Config
    from lidar3d.engine import Runner

    cfg = Config.fromfile(args.config)
    cfg.merge_from_dotlist(args.cfg_options)
    cfg.work_dir = args.work_dir
    cfg.resume = False
    start = time.time()
    print(f"[demo] training {_short(args.config)} -> {_short(args.work_dir)}")
    runner = Runner.from_cfg(cfg, device=args.device)
    runner.train()
    best = runner.best.get("file")
    ckpt = os.path.join(args.work_dir, best) if best else os.path.join(args.work_dir, "latest.pth")
    print(f"[demo] evaluating {_short(ckpt)}")
    metrics = Runner.from_cfg(cfg, device=args.device).test(ckpt)
    shown = {k: v for k, v in metrics.items() if "/" not in k} or metrics
    print("[demo] metrics: " + strict_json.dumps(shown, indent=None))
    primary = runner.primary_metric
    if primary in metrics:
        print(f"[demo] {primary} = {metrics[primary]:.4f}  ({time.time() - start:.0f} s)")
    return metrics


if __name__ == "__main__":
    main()
