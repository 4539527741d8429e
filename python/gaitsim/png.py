"""PNG files of RGB frames with the standard library alone (zlib)."""

import struct
import zlib

import numpy as np


def save_png(path, rgb):
    """Writes an (height, width, 3) uint8 image, or a list of them side by side (a strip)."""
    if isinstance(rgb, (list, tuple)):
        rgb = np.concatenate(list(rgb), axis=1)
    a = np.ascontiguousarray(rgb, dtype=np.uint8)
    if a.ndim != 3 or a.shape[2] != 3:
        raise ValueError(f"save_png: expected height x width x 3 bytes, got shape {a.shape}")
    h, w, _ = a.shape
    raw = b"".join(b"\x00" + a[r].tobytes() for r in range(h))

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)) +
                chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))
