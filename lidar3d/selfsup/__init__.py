"""Self-supervised 2D-laser training from a calibrated camera (thesis chapter 5)."""
from . import robust_losses  # noqa: F401  (registers LOSSES)
from .cameras import project_points  # noqa: F401
from .pseudo_labels import (PseudoLabelConfig, generate_pseudo_labels, pseudo_label_targets,  # noqa: F401
                            select_boxes, estimate_centers, background_mask, label_rates)
from . import pseudo_label_dataset  # noqa: F401  (registers DATASETS)
from . import cached_dataset  # noqa: F401  (registers DATASETS)
