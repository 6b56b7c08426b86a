"""BaseMetric: accumulate per-sample records, compute the metric once at the end.

``process(predictions, batch)`` turns one batch of model predictions (a list with one dict per
sample) and its batch dict into picklable records appended to ``self.results``. ``compute(results)``
turns all records into ``{name: float}``. The runner gathers ``results`` from every rank before
``compute`` so distributed evaluation equals single-process evaluation.
"""
from __future__ import annotations

from typing import Any, Dict, List


class BaseMetric:
    """Subclasses implement :meth:`process` and :meth:`compute`."""

    #: name of the headline value in ``compute()``'s dict (used for best-checkpoint selection)
    primary: str = ""
    #: 'greater' when a larger primary value is better (AP, mIoU), 'less' otherwise (an error)
    primary_rule: str = "greater"

    def __init__(self):
        self.results: List[Any] = []

    def reset(self) -> None:
        self.results = []

    def process(self, predictions: List[Dict[str, Any]], batch: Dict[str, Any]) -> None:
        raise NotImplementedError

    def compute(self, results: List[Any]) -> Dict[str, float]:
        raise NotImplementedError

    def evaluate(self) -> Dict[str, float]:
        """Compute over this process's results and reset."""
        out = self.compute(self.results)
        self.reset()
        return out
