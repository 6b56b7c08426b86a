"""models/heads."""
from . import seg_head  # noqa: F401
from . import center_head  # noqa: F401
from . import three_detr_head  # noqa: F401
