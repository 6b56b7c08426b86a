"""Point-file readers: real JRDB binary_compressed PCDs, round trips, and bad files named in errors."""
import os

import numpy as np
import pytest

from lidar3d.datasets.io import (DataFormatError, read_pcd, read_ply_vertices, read_points_bin, write_pcd,
                                 write_ply_vertices, write_points_bin)
from lidar3d.datasets.io.lzf import lzf_compress_literal, lzf_decompress

JRDB_SEQ = "bytes-cafe-2019-02-07_0"


def test_real_jrdb_pcd_binary_compressed(shared_data):
    for sensor, count, imax in (("upper_velodyne", 18417, 108), ("lower_velodyne", 17297, 133)):
        f = read_pcd(shared_data / "jrdb/train_dataset/pointclouds" / sensor / JRDB_SEQ / "000000.pcd")
        assert list(f) == ["x", "y", "z", "intensity", "ring"]
        assert f["x"].shape == (count,) and f["ring"].dtype == np.uint16
        assert f["ring"].min() == 0 and f["ring"].max() == 15
        assert f["intensity"].max() == imax
        assert np.isfinite(f["x"]).all()


@pytest.mark.parametrize("kind", ["ascii", "binary", "binary_compressed"])
def test_pcd_round_trip(tmp_path, kind):
    rng = np.random.default_rng(0)
    fields = dict(x=rng.normal(size=50).astype(np.float32), y=rng.normal(size=50).astype(np.float32),
                  ring=rng.integers(0, 16, 50).astype(np.uint16))
    write_pcd(tmp_path / "a.pcd", fields, data=kind)
    back = read_pcd(tmp_path / "a.pcd")
    for k, v in fields.items():
        np.testing.assert_array_equal(back[k], v)


def test_lzf_back_references():
    # hand-built stream: literal "abc", then a back-reference of length 7 at distance 3 (overlapping)
    stream = bytes([2]) + b"abc" + bytes([(5 << 5) | 0, 2])
    assert lzf_decompress(stream, 10) == b"abcabcabca"
    assert lzf_decompress(lzf_compress_literal(b"hello world" * 9), 99) == b"hello world" * 9
    with pytest.raises(ValueError):
        lzf_decompress(bytes([(1 << 5), 10]), 3)


def test_bin_round_trip_and_bad_files(tmp_path):
    pts = np.arange(40, dtype=np.float32).reshape(10, 4)
    write_points_bin(tmp_path / "a.bin", pts)
    np.testing.assert_array_equal(read_points_bin(tmp_path / "a.bin"), pts)
    with open(tmp_path / "trunc.bin", "wb") as f:
        f.write(pts.tobytes()[:-6])
    with pytest.raises(DataFormatError, match=r"trunc\.bin.*not a multiple of 16"):
        read_points_bin(tmp_path / "trunc.bin")
    open(tmp_path / "empty.bin", "wb").close()
    with pytest.raises(DataFormatError, match=r"empty\.bin.*empty scan"):
        read_points_bin(tmp_path / "empty.bin")
    pts[3, 1] = np.nan
    write_points_bin(tmp_path / "nan.bin", pts)
    with pytest.raises(DataFormatError, match=r"nan\.bin.*NaN.*point 3"):
        read_points_bin(tmp_path / "nan.bin")
    with pytest.raises(DataFormatError, match="missing.bin: file not found"):
        read_points_bin(tmp_path / "missing.bin")


def test_pcd_truncated(tmp_path):
    write_pcd(tmp_path / "a.pcd", dict(x=np.ones(20, np.float32)), data="binary_compressed")
    raw = open(tmp_path / "a.pcd", "rb").read()
    open(tmp_path / "t.pcd", "wb").write(raw[:-10])
    with pytest.raises(DataFormatError, match=r"t\.pcd.*truncated"):
        read_pcd(tmp_path / "t.pcd")


def test_ply_round_trip_and_ascii(tmp_path):
    v = dict(x=np.arange(5, dtype=np.float32), y=np.ones(5, np.float32), z=np.zeros(5, np.float32),
             red=np.arange(5, dtype=np.uint8), label=np.arange(5, dtype=np.uint16))
    write_ply_vertices(tmp_path / "m.ply", v, faces=np.array([[0, 1, 2], [2, 3, 4]]))
    back = read_ply_vertices(tmp_path / "m.ply")
    for k in v:
        np.testing.assert_array_equal(back[k], v[k])
    text = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nend_header\n1 2\n3\n"
    open(tmp_path / "a.ply", "w").write(text)
    with pytest.raises(DataFormatError, match=r"a\.ply:8: expected 2 values, got 1"):
        read_ply_vertices(tmp_path / "a.ply")
    raw = open(tmp_path / "m.ply", "rb").read()
    open(tmp_path / "t.ply", "wb").write(raw[:raw.find(b"end_header") + 20])
    with pytest.raises(DataFormatError, match=r"t\.ply: truncated"):
        read_ply_vertices(tmp_path / "t.ply")
