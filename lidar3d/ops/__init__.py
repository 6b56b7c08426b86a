"""ops."""
from .boxes import *  # noqa: F401,F403  (box ops: IoU, NMS, points-in-boxes, coders)
