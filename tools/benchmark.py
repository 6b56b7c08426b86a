#!/usr/bin/env python
"""Benchmarks: `python tools/benchmark.py NAME [options]`.

Each NAME is a module `tools/benchmarks/NAME.py` with `add_arguments(parser)` (optional) and
`run(args) -> dict`. The result is printed as JSON; the module itself writes its table into
`docs/benchmarks.md` (see `tools/benchmarks/common.py`). `all` runs every benchmark in turn.
"""
import argparse
import importlib
import os
import pkgutil
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)

from lidar3d.utils import strict_json  # noqa: E402


def available():
    return sorted(m.name for m in pkgutil.iter_modules([os.path.join(HERE, "benchmarks")])
                  if m.name != "common" and not m.name.startswith("_"))


def main(argv=None):
    names = available()
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="name", required=True)
    for name in names:
        mod = importlib.import_module(f"benchmarks.{name}")
        p = sub.add_parser(name, help=(mod.__doc__ or "").strip().splitlines()[0] if mod.__doc__ else None,
                           conflict_handler="resolve")  # a module may re-declare --threads/--no-write
        p.add_argument("--threads", type=int, default=2, help="torch CPU threads (default 2)")
        p.add_argument("--no-write", action="store_true", help="print JSON only; leave docs/benchmarks.md alone")
        if hasattr(mod, "add_arguments"):
            mod.add_arguments(p)
    sub.add_parser("all", help="run every benchmark with default options")
    args = parser.parse_args(argv)
    import torch
    todo = names if args.name == "all" else [args.name]
    out = {}
    for name in todo:
        mod = importlib.import_module(f"benchmarks.{name}")
        if args.name == "all":
            p = argparse.ArgumentParser(conflict_handler="resolve")
            p.add_argument("--threads", type=int, default=2)
            p.add_argument("--no-write", action="store_true")
            if hasattr(mod, "add_arguments"):
                mod.add_arguments(p)
            margs = p.parse_args([])
        else:
            margs = args
        torch.set_num_threads(margs.threads)
        out[name] = mod.run(margs)
    print(strict_json.dumps(out if len(out) > 1 else out[todo[0]], indent=2, default=str))


if __name__ == "__main__":
    main()
