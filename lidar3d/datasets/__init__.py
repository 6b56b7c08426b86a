"""Datasets: real-format loaders, synthetic worlds, transforms and collate."""
from . import synthetic  # noqa: F401
from . import kitti_dataset  # noqa: F401
from . import nuscenes_dataset  # noqa: F401
from . import scannet_dataset  # noqa: F401
from . import jrdb_dataset  # noqa: F401
from . import drow_dataset  # noqa: F401
from . import transforms  # noqa: F401
