"""Points per object: counts come from the instance mask, per class, and rows summarise them."""
import numpy as np
import pytest

from _benchmark_args import load

box_points = load("box_points")


class _Toy:
    CLASSES = ("car", "pedestrian")

    def __init__(self, samples):
        self.samples = samples

    def __len__(self):
        return len(self.samples)

    def get_sample(self, i):
        return self.samples[i]


def _sample(mask, labels, xy):
    boxes = np.zeros((len(labels), 7), np.float32)
    boxes[:, :2] = xy
    return dict(pts_instance_mask=np.array(mask), gt_labels=np.array(labels), gt_boxes=boxes)


def test_counts_are_the_points_of_each_box_instance_by_class():
    ds = _Toy([_sample([0, 0, 0, 1, -1, 1], [0, 1], [[3, 4], [6, 8]]),
               _sample([-1, -1], [1], [[0, 1]])])                     # a box with no points counts 0
    counts = box_points.box_point_counts(ds)
    assert counts == {"car": [(3, 5.0)], "pedestrian": [(2, 10.0), (0, 1.0)]}
    rows = {r["class"]: r for r in box_points.class_rows("x.py", counts)}
    assert rows["pedestrian"]["boxes"] == 2 and rows["pedestrian"]["median points"] == 1.0
    assert rows["pedestrian"]["< 5 points"] == 1.0 and rows["car"]["< 5 points"] == 1.0
    assert box_points.box_point_counts(ds, samples=1)["pedestrian"] == [(2, 10.0)]


def test_a_dataset_without_instance_masks_is_named_in_the_error():
    ds = _Toy([dict(gt_labels=np.array([0]), gt_boxes=np.zeros((1, 7)))])
    with pytest.raises(KeyError, match="sample 0 of _Toy has no pts_instance_mask"):
        box_points.box_point_counts(ds)


def test_the_sim3d_configs_run_on_a_few_samples():
    from _benchmark_args import parse
    args = parse(box_points, ["--samples", "2"])
    rows = box_points.run(args)["rows"]
    assert {r["class"] for r in rows} >= {"car", "pedestrian"} and all(r["boxes"] > 0 for r in rows)
