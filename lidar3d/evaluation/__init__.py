"""evaluation."""
from . import seg_metric  # noqa: F401
from . import box_ap  # noqa: F401
from . import kitti_ap  # noqa: F401
