"""models/detectors."""
from . import segmentor  # noqa: F401
