"""models/backbones."""
from . import pointnet2, second  # noqa: F401
