"""DROW loader on a fixture in the release format (no real DROW file exists here), metric via DistanceAP."""

import numpy as np
import pytest

from lidar3d.datasets.collate import collate
from lidar3d.datasets.drow_dataset import DROWDataset, drow_angles
from lidar3d.datasets.io import DataFormatError
from lidar3d.registry import DATASETS, METRICS, build

from _drow_layout import REC, write_recording


def test_loader_and_metric(tmp_path):
    write_recording(tmp_path / "train")
    ds = build(dict(type="DROWDataset", data_root=str(tmp_path), split="train", num_scans=5, scan_stride=2,
                    with_odometry=True), DATASETS)
    assert len(ds) == 4
    s = ds[0]                                           # annotated scan k = 4
    assert s["scans"].shape == (5, 450) and s["scan_angles"].shape == (450,)
    assert s["meta"]["scan_seqs"].tolist() == [1000, 1000, 1000, 1006, 1012]   # k = 0, 0, 0, 2, 4 (clamped)
    np.testing.assert_allclose(np.diff(drow_angles()), np.deg2rad(0.5), rtol=1e-4)
    assert drow_angles()[0] == pytest.approx(-np.deg2rad(112.25))
    # the annotated person lies on the scan's short-range bump: same angle grid for scans and labels
    c = s["gt_centers"][0]
    phi = np.arctan2(c[1], c[0])
    bump = s["scans"][-1] < 10
    assert ds.angles[bump].min() <= phi <= ds.angles[bump].max()
    assert np.hypot(*c) == pytest.approx(s["scans"][-1][bump][0], abs=1e-3)
    np.testing.assert_allclose(s["meta"]["odometry"][-1], [0.4, 0.0, 0.04], atol=1e-6)
    all3 = DROWDataset(str(tmp_path), classes=("person", "wheelchair", "walker"))
    assert all3[1]["gt_labels"].tolist() == [0, 2] and all3[0]["gt_labels"].tolist() == [0]
    samples = [ds[i] for i in range(len(ds))]
    metric = build(dict(type="DistanceAP"), METRICS)
    metric.process([dict(centers=x["gt_centers"], scores=np.ones(len(x["gt_centers"]))) for x in samples],
                   collate(samples))
    out = metric.evaluate()
    n = sum(len(x["gt_centers"]) for x in samples)   # the reference AP of a perfect detector: 1 - 1/#GT
    assert out["AP_0.5"] == pytest.approx(1 - 1 / n) and out["AP_0.3"] == pytest.approx(1 - 1 / n)
    assert out["peak_F1_0.5"] == pytest.approx(1.0) and out["EER_0.5"] == pytest.approx(1.0)


def test_bad_inputs(tmp_path):
    base = write_recording(tmp_path / "train")
    csv = tmp_path / "train" / (REC + ".csv")
    good = csv.read_text().splitlines()
    csv.write_text("\n".join(good[:2] + [good[2].rsplit(",", 1)[0]] + good[3:]) + "\n")
    with pytest.raises(DataFormatError, match=r"\.bag\.csv:3: expected 452 values"):
        DROWDataset(str(tmp_path))
    csv.write_text("\n".join(good[:5] + [good[5].replace("29.960", "nan", 1)] + good[6:]) + "\n")
    with pytest.raises(DataFormatError, match=r"\.bag\.csv:6: NaN in scan"):
        DROWDataset(str(tmp_path))
    csv.write_text("")
    with pytest.raises(DataFormatError, match=r"\.bag\.csv: no scan"):
        DROWDataset(str(tmp_path))
    csv.write_text("\n".join(good) + "\n")
    wp = tmp_path / "train" / (REC + ".wp")
    lines = wp.read_text().splitlines()
    wp.write_text("\n".join(lines[:1] + ["1027;[[1, 2]]"] + lines[2:]) + "\n")
    with pytest.raises(DataFormatError, match=r"\.bag\.wp:2: expected '<seq>,\[\[r, phi\]"):
        DROWDataset(str(tmp_path))
    wp.write_text("\n".join(lines[:1] + ["1028,[[3.0, 0.2]]"] + lines[2:]) + "\n")
    with pytest.raises(DataFormatError, match=r"annotated scan 1028 is not in"):
        DROWDataset(str(tmp_path), classes=("person",))
    with pytest.raises(DataFormatError, match="no DROW recording"):
        DROWDataset(str(tmp_path), split="val")
