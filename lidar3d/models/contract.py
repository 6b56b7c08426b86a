"""The contract between a model and the runner, metrics and tools: ``loss(batch)`` and ``predict(batch)``.

``batch`` is the dict that :func:`lidar3d.datasets.collate.collate` makes (docs/architecture.md).
``loss`` returns named tensors; the runner sums those whose key starts with ``loss`` and logs every
term. ``predict`` returns one dict per sample, with the keys the metric of that task reads:

* 3D detection: ``boxes_3d [K, 7]`` (LiDAR frame, ``(x, y, z, dx, dy, dz, yaw)``, ``[K, 9]`` with
  velocity), ``scores_3d [K]``, ``labels_3d [K]`` (indices into the model's ``class_names``);
* segmentation: ``pts_semantic_mask [N]`` for every input point of the sample;
* 2D laser detection: ``centers [K, 2]`` (metres, laser frame), ``scores [K]``.
"""
from __future__ import annotations

from typing import Any, Dict, List, Protocol, runtime_checkable

import torch


@runtime_checkable
class Model(Protocol):
    def loss(self, batch: Dict[str, Any]) -> Dict[str, torch.Tensor]: ...

    def predict(self, batch: Dict[str, Any]) -> List[Dict[str, Any]]: ...
