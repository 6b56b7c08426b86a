"""lidar3d: a pure-PyTorch model zoo for LiDAR point clouds.

Nothing heavy happens at import time; registries import their parts on first lookup.
"""
__version__ = "0.1.0"

from .config import Config  # noqa: E402,F401
from .registry import build  # noqa: E402,F401
