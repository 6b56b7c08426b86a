"""Tracklets from DR-SPAAM's attention (thesis 4.4.5): link each detection to one in the previous scan.

For a detection D_i^t, take the points that voted for it (``assignment == i``); each point's most
similar point in the previous scan is the neighbour with the largest SPAAM attention weight. The
previous detection that most of those points voted for is D_i's predecessor, accepted when the two
detections are closer than ``max_distance`` (0.5 m); D_i then extends that tracklet, otherwise it
starts a new one. A tracklet's confidence is the mean score of its detections. Models without
attention (DROW) fall back to the same beam index in the previous scan.

    builder = TrackletBuilder()
    for ranges in scans:
        centers, scores = detector(ranges)
        builder.update(centers, scores, detector.last)
    tracks = builder.tracklets(min_length=5, min_confidence=0.35)
"""
from __future__ import annotations

from typing import Any, Dict, List, Optional

import numpy as np


class TrackletBuilder:
    """Accumulates detections scan by scan into tracklets (see module docstring)."""

    def __init__(self, max_distance: float = 0.5):
        self.max_distance = max_distance
        self._tracks: List[Dict[str, list]] = []
        self._prev_track: Optional[np.ndarray] = None     # [K_prev] tracklet id of each previous detection
        self._prev_centers: Optional[np.ndarray] = None
        self._prev_assignment: Optional[np.ndarray] = None
        self.frame = 0

    def reset(self) -> None:
        self.__init__(self.max_distance)

    def predecessors(self, assignment: np.ndarray, num_dets: int, attention: Optional[np.ndarray],
                     window: Optional[int]) -> np.ndarray:
        """``[K]`` index of each detection's predecessor in the previous scan (-1 for none)."""
        pred = np.full(num_dets, -1, dtype=np.int64)
        if self._prev_assignment is None or num_dets == 0 or self._prev_assignment.shape != assignment.shape:
            return pred
        n = assignment.shape[0]
        if attention is not None:
            offset = np.argmax(attention, axis=1) - (window // 2)
            source = np.clip(np.arange(n) + offset, 0, n - 1)
        else:
            source = np.arange(n)
        prev_det = self._prev_assignment[source]                                   # [N]
        ok = (assignment >= 0) & (prev_det >= 0)
        k_prev = int(self._prev_centers.shape[0])
        if not ok.any() or k_prev == 0:
            return pred
        votes = np.bincount(assignment[ok] * k_prev + prev_det[ok], minlength=num_dets * k_prev)
        votes = votes.reshape(num_dets, k_prev)
        has = votes.max(1) > 0
        pred[has] = votes[has].argmax(1)
        return pred

    def update(self, centers: np.ndarray, scores: np.ndarray, last: Dict[str, Any]) -> np.ndarray:
        """Add one scan's detections (``Detector.last`` gives assignment / attention); returns track ids."""
        centers = np.asarray(centers, dtype=np.float64).reshape(-1, 2)
        scores = np.asarray(scores, dtype=np.float64).reshape(-1)
        assignment = np.asarray(last["assignment"], dtype=np.int64)
        pred = self.predecessors(assignment, centers.shape[0], last.get("attention"), last.get("window"))
        ids = np.full(centers.shape[0], -1, dtype=np.int64)
        if self._prev_centers is not None and (pred >= 0).any():
            close = np.linalg.norm(centers - self._prev_centers[np.clip(pred, 0, None)], axis=1) < self.max_distance
            link = (pred >= 0) & close
            ids[link] = self._prev_track[pred[link]]
            # Two detections claiming one predecessor: only the higher-scoring one continues it.
            order = np.argsort(-scores, kind="stable")
            taken = set()
            for i in order:  # per detection bookkeeping, K is small
                if ids[i] >= 0:
                    if ids[i] in taken:
                        ids[i] = -1
                    else:
                        taken.add(int(ids[i]))
        for i in range(centers.shape[0]):
            if ids[i] < 0:
                ids[i] = len(self._tracks)
                self._tracks.append(dict(frames=[], centers=[], scores=[]))
            t = self._tracks[ids[i]]
            t["frames"].append(self.frame)
            t["centers"].append(centers[i])
            t["scores"].append(scores[i])
        self._prev_track, self._prev_centers, self._prev_assignment = ids, centers, assignment
        self.frame += 1
        return ids

    def tracklets(self, min_length: int = 1, min_confidence: float = 0.0) -> List[Dict[str, Any]]:
        """Tracklets with at least ``min_length`` detections and mean score >= ``min_confidence``."""
        out = []
        for tid, t in enumerate(self._tracks):
            conf = float(np.mean(t["scores"]))
            if len(t["frames"]) >= min_length and conf >= min_confidence:
                out.append(dict(id=tid, frames=np.array(t["frames"]), centers=np.array(t["centers"]),
                                scores=np.array(t["scores"]), confidence=conf))
        return out


def plot_tracklets(tracklets: List[Dict[str, Any]], path: str, points: Optional[np.ndarray] = None,
                   gt_centers: Optional[np.ndarray] = None, title: str = "") -> None:
    """BEV PNG: overlaid scan points (grey), ground truth (green squares), tracklets coloured by time."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    fig, ax = plt.subplots(figsize=(7, 7))
    if points is not None and len(points):
        ax.scatter(points[:, 0], points[:, 1], s=0.3, c="tab:blue", alpha=0.3, linewidths=0)
    if gt_centers is not None and len(gt_centers):
        ax.scatter(gt_centers[:, 0], gt_centers[:, 1], s=12, marker="s", facecolors="none", edgecolors="green")
    last = max([int(t["frames"].max()) for t in tracklets] + [1])
    for t in tracklets:
        if len(t["centers"]) < 2:
            continue
        seg = np.stack([t["centers"][:-1], t["centers"][1:]], axis=1)
        lc = LineCollection(seg, cmap="viridis", linewidths=2)
        lc.set_array(t["frames"][1:] / last)
        lc.set_clim(0, 1)
        ax.add_collection(lc)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title or f"{len(tracklets)} tracklets")
    ax.autoscale()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
