"""evaluation."""
from . import seg_metric  # noqa: F401
from . import box_ap  # noqa: F401
from . import kitti_ap  # noqa: F401
from . import nuscenes_metric  # noqa: F401
from . import scannet_det_metric  # noqa: F401
from . import jrdb_metric  # noqa: F401
from . import ap_2d  # noqa: F401
from . import prediction_dump  # noqa: F401
