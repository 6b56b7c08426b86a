"""models/detectors."""
from . import segmentor  # noqa: F401
from . import three_detr  # noqa: F401
from . import centerpoint  # noqa: F401
