"""models/backbones."""
from . import pointnet2, second  # noqa: F401
from . import minkunet  # noqa: F401
from . import sparse_encoder, voxelnet  # noqa: F401
