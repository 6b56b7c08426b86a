"""Benchmark modules run by tools/benchmark.py (a regular package: dash installs a top-level `benchmarks` that would otherwise shadow this folder)."""
