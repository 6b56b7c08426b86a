"""Synthetic worlds: seeded simulators that produce samples in the real loaders' format."""
from .sim2d_laser import Sim2DLaser  # noqa: F401
from .sim_rooms import SimRooms  # noqa: F401
from .sim3d_lidar import Sim3DLidar  # noqa: F401
