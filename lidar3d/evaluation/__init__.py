"""evaluation."""
from . import seg_metric  # noqa: F401
