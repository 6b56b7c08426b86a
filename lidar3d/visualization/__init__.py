"""Visualization: headless matplotlib plots of samples (BEV PNGs). Matplotlib is imported lazily."""
