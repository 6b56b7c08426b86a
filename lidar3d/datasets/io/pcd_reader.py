"""PCD v0.7 reader/writer (``ascii``, ``binary`` and ``binary_compressed``), as JRDB ships its clouds."""
from __future__ import annotations

import struct
from typing import Dict, Sequence

import numpy as np

from .ascii_table import ascii_table
from .errors import DataFormatError, require_file
from .lzf import lzf_compress_literal, lzf_decompress

_TYPES = {("F", 4): "<f4", ("F", 8): "<f8", ("U", 1): "<u1", ("U", 2): "<u2", ("U", 4): "<u4",
          ("U", 8): "<u8", ("I", 1): "<i1", ("I", 2): "<i2", ("I", 4): "<i4", ("I", 8): "<i8"}


def _parse_header(raw: bytes, path):
    header, offset, line_no = {}, 0, 0
    while True:
        end = raw.find(b"\n", offset)
        if end < 0:
            raise DataFormatError(path, "PCD header has no DATA line", line=line_no + 1)
        line_no += 1
        line = raw[offset:end].decode("ascii", errors="replace").strip()
        offset = end + 1
        if not line or line.startswith("#"):
            continue
        key, *values = line.split()
        header[key.upper()] = values
        if key.upper() == "DATA":
            break
    for key in ("FIELDS", "SIZE", "TYPE"):
        if key not in header:
            raise DataFormatError(path, f"PCD header lacks {key}")
    fields = header["FIELDS"]
    counts = [int(c) for c in header.get("COUNT", ["1"] * len(fields))]
    if not (len(fields) == len(header["SIZE"]) == len(header["TYPE"]) == len(counts)):
        raise DataFormatError(path, "PCD header FIELDS/SIZE/TYPE/COUNT lengths differ")
    dtypes = []
    for name, size, typ in zip(fields, header["SIZE"], header["TYPE"]):
        key = (typ.upper(), int(size))
        if key not in _TYPES:
            raise DataFormatError(path, f"PCD field {name!r} has unsupported TYPE/SIZE {typ}/{size}")
        dtypes.append(_TYPES[key])
    try:
        if "POINTS" in header:
            num = int(header["POINTS"][0])
        else:
            num = int(header.get("WIDTH", ["0"])[0]) * int(header.get("HEIGHT", ["1"])[0])
    except (ValueError, IndexError):
        raise DataFormatError(path, f"PCD header POINTS / WIDTH / HEIGHT is not a number: "
                                    f"{header.get('POINTS') or (header.get('WIDTH'), header.get('HEIGHT'))}") from None
    return fields, dtypes, counts, num, header["DATA"][0].lower(), offset


def read_pcd(path) -> Dict[str, np.ndarray]:
    """Read a PCD file into ``{field: array [N] (or [N, COUNT])}`` in the file's own dtypes.

    ``binary_compressed`` is a uint32 compressed size, a uint32 raw size and an LZF payload that
    holds the fields one after another (all x, then all y, ...), not interleaved per point.
    """
    require_file(path)
    with open(path, "rb") as f:
        raw = f.read()
    fields, dtypes, counts, num, kind, offset = _parse_header(raw, path)
    body = raw[offset:]
    out: Dict[str, np.ndarray] = {}
    if kind == "ascii":
        text = body.decode("ascii", errors="replace").split("\n")
        rows = [ln.split() for ln in text if ln.strip()]
        width = sum(counts)
        table = ascii_table(rows, width, path, first_line=raw[:offset].count(b"\n") + 1)
        if len(table) != num:
            raise DataFormatError(path, f"the header declares {num} points, the file holds {len(table)}")
        col = 0
        for name, dt, c in zip(fields, dtypes, counts):
            v = table[:, col:col + c].astype(dt)
            out[name] = v[:, 0] if c == 1 else v
            col += c
    elif kind == "binary":
        dt = np.dtype([(f"f{i}", d, (c,)) for i, (d, c) in enumerate(zip(dtypes, counts))])
        if len(body) < num * dt.itemsize:
            raise DataFormatError(path, f"binary body has {len(body)} B, {num} points need {num * dt.itemsize} B")
        rec = np.frombuffer(body, dtype=dt, count=num)
        for i, (name, c) in enumerate(zip(fields, counts)):
            v = rec[f"f{i}"]
            out[name] = v[:, 0].copy() if c == 1 else v.copy()
    elif kind == "binary_compressed":
        if len(body) < 8:
            raise DataFormatError(path, "binary_compressed body shorter than its 8-byte size header")
        csize, usize = struct.unpack("<II", body[:8])
        if len(body) < 8 + csize:
            raise DataFormatError(path, f"compressed payload truncated ({len(body) - 8} of {csize} B)")
        try:
            payload = lzf_decompress(body[8:8 + csize], usize)
        except ValueError as err:
            raise DataFormatError(path, f"corrupt LZF payload: {err}") from None
        pos = 0
        for name, dt, c in zip(fields, dtypes, counts):
            nbytes = num * c * np.dtype(dt).itemsize
            if pos + nbytes > len(payload):
                raise DataFormatError(path, f"decompressed payload too short for field {name!r}")
            v = np.frombuffer(payload, dtype=dt, count=num * c, offset=pos).copy()
            out[name] = v if c == 1 else v.reshape(num, c)
            pos += nbytes
    else:
        raise DataFormatError(path, f"unsupported PCD DATA kind {kind!r}")
    return out


def pcd_points(fields: Dict[str, np.ndarray], names: Sequence[str] = ("x", "y", "z", "intensity"),
               path="<pcd>") -> np.ndarray:
    """Stack the named PCD fields into a float32 ``[N, len(names)]`` array."""
    missing = [n for n in names if n not in fields]
    if missing:
        raise DataFormatError(path, f"PCD lacks field(s) {missing}; has {list(fields)}")
    return np.stack([fields[n].astype(np.float32) for n in names], axis=1)


def write_pcd(path, fields: Dict[str, np.ndarray], data: str = "binary_compressed") -> None:
    """Write 1-D fields as a PCD v0.7 file (``ascii``, ``binary`` or literal-LZF ``binary_compressed``)."""
    names = list(fields)
    arrays = [np.asarray(fields[n]) for n in names]
    num = len(arrays[0])
    kinds = {"f": "F", "u": "U", "i": "I"}
    header = ["# .PCD v0.7 - Point Cloud Data file format", "VERSION 0.7", "FIELDS " + " ".join(names),
              "SIZE " + " ".join(str(a.dtype.itemsize) for a in arrays),
              "TYPE " + " ".join(kinds[a.dtype.kind] for a in arrays), "COUNT " + " ".join("1" for _ in arrays),
              f"WIDTH {num}", "HEIGHT 1", "VIEWPOINT 0 0 0 1 0 0 0", f"POINTS {num}", f"DATA {data}"]
    head = ("\n".join(header) + "\n").encode("ascii")
    if data == "ascii":
        body = "\n".join(" ".join(repr(a[i].item()) for a in arrays) for i in range(num)).encode() + b"\n"
    elif data == "binary":
        dt = np.dtype([(n, a.dtype.newbyteorder("<")) for n, a in zip(names, arrays)])
        rec = np.empty(num, dtype=dt)
        for n, a in zip(names, arrays):
            rec[n] = a
        body = rec.tobytes()
    elif data == "binary_compressed":
        raw = b"".join(a.astype(a.dtype.newbyteorder("<")).tobytes() for a in arrays)
        comp = lzf_compress_literal(raw)
        body = struct.pack("<II", len(comp), len(raw)) + comp
    else:
        raise ValueError(f"unknown PCD DATA kind {data!r}")
    with open(path, "wb") as f:
        f.write(head + body)
