"""models/lidar2d."""
from .drow import DROW  # noqa: F401,E402
from .dr_spaam import DRSPAAM  # noqa: F401,E402
from .jump_baseline import JumpDistanceDetector  # noqa: F401,E402
