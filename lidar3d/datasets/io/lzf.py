"""LZF decompression (the codec of PCD ``binary_compressed``), pure Python, no extension needed."""
from __future__ import annotations


def lzf_decompress(data: bytes, expected_size: int) -> bytes:
    """Decode an LZF stream into exactly ``expected_size`` bytes.

    Format: a control byte ``c``; ``c < 32`` starts a literal run of ``c + 1`` bytes; otherwise
    ``c >> 5`` is a length (7 means "add the next byte") and the low 5 bits plus the next byte give a
    back-reference distance. Overlapping references repeat the referenced pattern, which is copied
    as a slice (no loop over single bytes). Raises ``ValueError`` on a corrupt stream.
    """
    src = memoryview(data)
    out = bytearray()
    ip, n = 0, len(src)
    while ip < n:
        ctrl = src[ip]
        ip += 1
        if ctrl < 32:
            run = ctrl + 1
            if ip + run > n:
                raise ValueError("LZF literal run past the end of the input")
            out += src[ip:ip + run]
            ip += run
            continue
        length = ctrl >> 5
        if length == 7:
            if ip >= n:
                raise ValueError("LZF stream ends inside a length byte")
            length += src[ip]
            ip += 1
        if ip >= n:
            raise ValueError("LZF stream ends inside a back-reference")
        dist = ((ctrl & 0x1F) << 8) + src[ip] + 1
        ip += 1
        length += 2
        start = len(out) - dist
        if start < 0:
            raise ValueError("LZF back-reference before the start of the output")
        if dist >= length:
            out += out[start:start + length]
        else:
            pattern = bytes(out[start:])
            out += (pattern * (length // dist + 1))[:length]
    if len(out) != expected_size:
        raise ValueError(f"LZF output has {len(out)} bytes, header says {expected_size}")
    return bytes(out)


def lzf_compress_literal(data: bytes) -> bytes:
    """A valid (uncompressed, literal-only) LZF stream for ``data``: used to write test fixtures."""
    out = bytearray()
    for i in range(0, len(data), 32):
        chunk = data[i:i + 32]
        out.append(len(chunk) - 1)
        out += chunk
    return bytes(out)
