"""PNG file contents of an 8-bit pixel buffer (the figures' encoder).

A rendered figure is mostly flat colour, so the PNG row filters PIL tries on every row (what
``savefig`` uses) buy little: writing the rows unfiltered and deflating them at a fast zlib level
costs about a seventh of PIL's encode of the same pixels (7 ms against 45 ms for a 1023 x 649
site map) and gives a file of about the same size. The format is the PNG specification's
(https://www.w3.org/TR/png/): signature, ``IHDR``, ``pHYs`` (the resolution), ``IDAT``, ``IEND``.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np
from numpy.typing import NDArray

_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_INCH_M = 0.0254


def _chunk(kind: bytes, data: bytes) -> bytes:
    return (struct.pack(">I", len(data)) + kind + data
            + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))


def _rgb(px: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """The (H, W, 3) colour bytes of an (H, W, 4) buffer: the alpha bytes dropped by PIL's
    conversion (a C loop over the pixels; numpy's copy of the strided ``px[..., :3]`` took
    ~12 ms of a 1000 x 1000 figure's ~30 ms encoding)."""
    from PIL import Image  # matplotlib's own dependency, imported with it

    h, w = px.shape[:2]
    if h == 0 or w == 0:
        return px[..., :3]
    img = Image.frombuffer("RGBA", (w, h), np.ascontiguousarray(px), "raw", "RGBA", 0, 1)
    return np.frombuffer(img.convert("RGB").tobytes(), dtype=np.uint8).reshape(h, w, 3)


def encode_png(rgba: NDArray[np.uint8], dpi: float | None = None, *, level: int = 3) -> bytes:
    """PNG bytes of ``rgba`` (H, W, 4) uint8, row 0 at the top (a canvas's ``buffer_rgba``).

    Written as RGB when every pixel is opaque (a figure on its own face colour), else as RGBA;
    ``dpi`` (if given) is stored as the physical pixel size; ``level``: zlib's compression level.
    """
    px = np.asarray(rgba)
    if px.dtype != np.uint8 or px.ndim != 3 or px.shape[2] != 4:
        raise ValueError(f"rgba: expected an (H, W, 4) uint8 array, got {px.dtype} {px.shape}")
    h, w = px.shape[:2]
    opaque = bool(px[..., 3].min() == 255) if px.size else True
    channels = 3 if opaque else 4
    rows = np.empty((h, 1 + w * channels), dtype=np.uint8)
    rows[:, 0] = 0  # filter type 0 (none) on every row
    rows[:, 1:] = (_rgb(px) if opaque else px).reshape(h, w * channels)
    head = struct.pack(">IIBBBBB", w, h, 8, 2 if opaque else 6, 0, 0, 0)
    out = [_SIGNATURE, _chunk(b"IHDR", head)]
    if dpi is not None and dpi > 0:
        ppm = round(dpi / _INCH_M)
        out.append(_chunk(b"pHYs", struct.pack(">IIB", ppm, ppm, 1)))
    out.append(_chunk(b"IDAT", zlib.compress(rows, level)))
    out.append(_chunk(b"IEND", b""))
    return b"".join(out)
