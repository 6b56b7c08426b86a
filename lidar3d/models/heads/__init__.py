"""models/heads."""
from . import seg_head  # noqa: F401
