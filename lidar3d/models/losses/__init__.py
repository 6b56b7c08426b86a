"""models/losses."""
from . import cross_entropy  # noqa: F401
from . import focal, l1, giou  # noqa: F401
