"""The figure life cycle every plot shares: draw into given axes, or make a figure, save it, close it."""
from __future__ import annotations

from typing import Optional, Tuple


def axes_for(ax, figsize: Tuple[float, float], dpi: int = 110):
    """``(ax, own)``: ``ax`` itself, or new axes of a headless (Agg) figure that the caller then owns."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if ax is not None:
        return ax, False
    _, ax = plt.subplots(figsize=figsize, dpi=dpi)
    return ax, True


def finish(ax, own: bool, path: Optional[str]):
    """Lay out, write ``path`` (PNG) and close the figure when this plot made it; return ``ax``."""
    if own:
        import matplotlib.pyplot as plt
        fig = ax.figure
        fig.tight_layout()
        if path:
            fig.savefig(path)
        plt.close(fig)
    return ax
