"""Point-cloud operations in plain PyTorch: voxelize, FPS, kNN, ball query, interpolation, scatter."""
from .ball_query import ball_query  # noqa: F401
from .farthest_point_sample import farthest_point_sample  # noqa: F401
from .group_points import group_points  # noqa: F401
from .interpolate import three_nn_interpolate  # noqa: F401
from .knn import knn  # noqa: F401
from .scatter import scatter_max, scatter_mean, scatter_sum  # noqa: F401
from .voxelize import Voxels, grid_size, voxelize  # noqa: F401
from .boxes import *  # noqa: F401,F403  (box ops, see boxes.__all__)
