"""A DROW v2 recording in the release format (csv + wp/wc/wa + odom2), written by the tests."""
import json

import numpy as np

from lidar3d.datasets.drow_dataset import drow_angles

REC = "run_2015-11-26-15-52-55-l.bag"


def write_recording(folder, num=30, annotated=(4, 9, 14, 19), seed=0):
    """Scans with a person as a bump of short ranges at a known (r, phi); every 5th scan annotated."""
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    ang = drow_angles()
    lines, wp, wc, wa, odom = [], [], [], [], []
    for k in range(num):
        seq = 1000 + 3 * k
        r, phi = 3.0 + 0.05 * k, 0.2
        ranges = np.full(450, 29.96)
        ranges[np.abs(ang - phi) < 0.05] = r
        lines.append(",".join([str(seq), f"{100 + k / 15:.6f}"] + [f"{v:.3f}" for v in ranges]))
        odom.append(f"{seq},{100 + k / 15:.6f},{0.1 * k:.4f},0.0,{0.01 * k:.4f}")
        if k in annotated:
            wp.append(f"{seq},{json.dumps([[r, phi]])}")
            wc.append(f"{seq},[]")
            wa.append(f"{seq},{json.dumps([[2.0, -1.0]]) if k == 9 else '[]'}")
    base = folder / REC
    for ext, content in ((".csv", lines), (".wp", wp), (".wc", wc), (".wa", wa), (".odom2", odom)):
        (folder / (REC + ext)).write_text("\n".join(content) + "\n")
    return base
