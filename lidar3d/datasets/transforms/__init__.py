"""Data transforms (TRANSFORMS registry): each takes a sample dict and returns it, seeded where random."""
from . import global_rot_scale_trans  # noqa: F401
from . import multi_sweep  # noqa: F401
from . import object_sample  # noqa: F401
from . import point_range_filter  # noqa: F401
from . import point_shuffle  # noqa: F401
from . import random_flip  # noqa: F401
from . import room_crop  # noqa: F401
from . import scan_subsample  # noqa: F401
