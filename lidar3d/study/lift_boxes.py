"""3D person boxes for a 2D-laser detector (thesis 6.2): its BEV boxes (or centres) lifted with the mean
height and vertical centre of the training boxes, so AP_box / AP_BEV can score it next to a 3D detector."""
from __future__ import annotations

from typing import Dict, Optional, Sequence, Tuple

import numpy as np

MEAN_BEV_SIZE = (0.9, 0.5)       # (dx = length, dy = width) m: the thesis's mean JRDB person footprint


def mean_box_height(gt_boxes: Sequence[np.ndarray]) -> Dict[str, float]:
    """Mean gravity-centre ``cz`` and height ``dz`` (m) of person boxes ``[M_i, 7]`` from training frames."""
    boxes = np.concatenate([np.asarray(b, dtype=np.float64).reshape(-1, 7) for b in gt_boxes]) if len(gt_boxes) \
        else np.zeros((0, 7))
    if len(boxes) == 0:
        raise ValueError("mean_box_height: no training boxes to average")
    return dict(cz=float(boxes[:, 2].mean()), dz=float(boxes[:, 5].mean()), dx=float(boxes[:, 3].mean()),
                dy=float(boxes[:, 4].mean()), count=int(len(boxes)))


def lift_bev(centers: np.ndarray, cz: float, dz: float, bev_boxes: Optional[np.ndarray] = None,
             size: Tuple[float, float] = MEAN_BEV_SIZE) -> np.ndarray:
    """Boxes ``[K, 7]`` from centres ``[K, 2]`` (and optional BEV boxes ``[K, 5]`` x, y, w, l, yaw, as the
    DR-SPAAM box head gives them: w across, l along the heading). Without BEV boxes the footprint is
    ``size`` with yaw 0."""
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 2)
    k = len(centers)
    out = np.zeros((k, 7))
    out[:, :2] = centers
    out[:, 2], out[:, 5] = cz, dz
    if bev_boxes is not None and len(bev_boxes):
        b = np.asarray(bev_boxes, dtype=np.float64).reshape(-1, 5)
        out[:, 3], out[:, 4], out[:, 6] = b[:, 3], b[:, 2], b[:, 4]
    else:
        out[:, 3], out[:, 4] = size
    return out
