"""Inference APIs: a trained model behind a small call, for robots and scripts."""
from .detector import Detector  # noqa: F401
