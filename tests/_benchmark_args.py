"""Helpers for the benchmark tests: import a module of tools/benchmarks, parse its options."""
import argparse
import importlib
import os
import sys

TOOLS = os.path.join(os.path.abspath(os.path.join(os.path.dirname(__file__), "..")), "tools")


def load(name: str):
    """The module ``tools/benchmarks/<name>.py``."""
    sys.path.insert(0, TOOLS)
    try:
        return importlib.import_module(f"benchmarks.{name}")
    finally:
        sys.path.remove(TOOLS)


def parse(module, argv):
    """``module``'s options parsed from ``argv``, with ``no_write`` set (tests never write docs)."""
    parser = argparse.ArgumentParser()
    module.add_arguments(parser)
    args = parser.parse_args(argv)
    args.no_write = True
    return args
