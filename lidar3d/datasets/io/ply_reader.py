"""PLY reader/writer for vertex data (ascii and binary little/big endian), as ScanNet ships meshes.

Only the ``vertex`` element is decoded (ScanNet's ``*_vh_clean_2.ply`` and ``*.labels.ply`` keep
x, y, z, red, green, blue, alpha and label there); elements after it (faces) are skipped. open3d is
not needed: the format is simple enough to read with numpy directly, which also keeps extra vertex
properties such as ``label`` that open3d drops.
"""
from __future__ import annotations

from typing import Dict, List, Tuple

import numpy as np

from .ascii_table import ascii_table
from .errors import DataFormatError, require_file

_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
              "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
              "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}


def _parse_header(raw: bytes, path) -> Tuple[str, List[Tuple[str, int, list]], int]:
    end = raw.find(b"end_header")
    if not raw.startswith(b"ply") or end < 0:
        raise DataFormatError(path, "not a PLY file (no 'ply' magic or no end_header)", line=1)
    stop = raw.find(b"\n", end) + 1
    lines = raw[:stop].decode("ascii", errors="replace").splitlines()
    fmt, elements = None, []
    for no, line in enumerate(lines, start=1):
        tok = line.split()
        if not tok or tok[0] in ("ply", "comment", "obj_info", "end_header"):
            continue
        if tok[0] == "format":
            fmt = tok[1]
        elif tok[0] == "element":
            elements.append((tok[1], int(tok[2]), []))
        elif tok[0] == "property":
            if not elements:
                raise DataFormatError(path, "property before any element", line=no)
            if tok[1] == "list":
                elements[-1][2].append((tok[4], "list", tok[2], tok[3]))
            else:
                if tok[1] not in _PLY_TYPES:
                    raise DataFormatError(path, f"unknown PLY property type {tok[1]!r}", line=no)
                elements[-1][2].append((tok[2], _PLY_TYPES[tok[1]]))
        else:
            raise DataFormatError(path, f"unexpected header line {line!r}", line=no)
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise DataFormatError(path, f"unsupported PLY format {fmt!r}")
    return fmt, elements, stop


def read_ply_vertices(path) -> Dict[str, np.ndarray]:
    """Read the ``vertex`` element of a PLY file as ``{property: array [N]}``."""
    require_file(path)
    with open(path, "rb") as f:
        raw = f.read()
    fmt, elements, offset = _parse_header(raw, path)
    order = "<" if fmt == "binary_little_endian" else ">"
    for name, count, props in elements:
        if name == "vertex":
            break
        if fmt != "ascii":
            if any(p[1] == "list" for p in props):
                raise DataFormatError(path, f"element {name!r} with list properties precedes 'vertex'")
            offset += count * sum(np.dtype(p[1]).itemsize for p in props)
    else:
        raise DataFormatError(path, "PLY file has no 'vertex' element")
    if any(p[1] == "list" for p in props):
        raise DataFormatError(path, "list properties in 'vertex' are not supported")
    if fmt == "ascii":
        text = raw[offset:].decode("ascii", errors="replace").splitlines()
        skip = sum(c for n, c, _ in elements[:elements.index((name, count, props))])
        rows = [ln.split() for ln in text[skip:skip + count]]
        header_lines = raw[:offset].count(b"\n")
        if len(rows) < count:
            raise DataFormatError(path, f"{count} vertices declared, {len(rows)} present")
        table = ascii_table(rows, len(props), path, first_line=header_lines + skip + 1)
        return {p[0]: table[:, i].astype(p[1]) for i, p in enumerate(props)}
    dt = np.dtype([(p[0], order + p[1]) for p in props])
    if len(raw) - offset < count * dt.itemsize:
        raise DataFormatError(path, f"truncated: {count} vertices need {count * dt.itemsize} B, "
                                    f"{len(raw) - offset} B present")
    rec = np.frombuffer(raw, dtype=dt, count=count, offset=offset)
    return {p[0]: rec[p[0]].astype(p[1]) for p in props}


def write_ply_vertices(path, vertices: Dict[str, np.ndarray], faces: np.ndarray = None) -> None:
    """Write a binary little-endian PLY with the given vertex properties (and optional triangles)."""
    names = list(vertices)
    inverse = {"i1": "char", "u1": "uchar", "i2": "short", "u2": "ushort", "i4": "int", "u4": "uint",
               "f4": "float", "f8": "double"}
    arrays = [np.asarray(vertices[n]) for n in names]
    num = len(arrays[0])
    head = ["ply", "format binary_little_endian 1.0", f"element vertex {num}"]
    head += [f"property {inverse[a.dtype.str[1:]]} {n}" for n, a in zip(names, arrays)]
    if faces is not None:
        head += [f"element face {len(faces)}", "property list uchar int vertex_indices"]
    head.append("end_header")
    dt = np.dtype([(n, "<" + a.dtype.str[1:]) for n, a in zip(names, arrays)])
    rec = np.empty(num, dtype=dt)
    for n, a in zip(names, arrays):
        rec[n] = a
    body = rec.tobytes()
    if faces is not None:
        fdt = np.dtype([("n", "u1"), ("idx", "<i4", (3,))])
        frec = np.empty(len(faces), dtype=fdt)
        frec["n"] = 3
        frec["idx"] = faces
        body += frec.tobytes()
    with open(path, "wb") as f:
        f.write(("\n".join(head) + "\n").encode("ascii") + body)
