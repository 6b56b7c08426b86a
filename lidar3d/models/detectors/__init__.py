"""models/detectors."""
