"""Datasets: real-format loaders, synthetic worlds, transforms and collate."""
from . import synthetic  # noqa: F401
