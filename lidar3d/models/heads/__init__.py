"""models/heads."""
from . import seg_head  # noqa: F401
from . import center_head  # noqa: F401
from . import detr3d_head  # noqa: F401
