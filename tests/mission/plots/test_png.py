"""The PNG encoder: what it writes reads back as the same pixels, size and resolution."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from mission.plots.png import encode_png


def _read(png: bytes) -> Image.Image:
    img = Image.open(io.BytesIO(png))
    img.load()
    return img


def test_an_opaque_buffer_is_written_as_rgb_with_the_same_pixels() -> None:
    rng = np.random.default_rng(4)
    px = rng.integers(0, 256, size=(37, 53, 4), dtype=np.uint8)
    px[..., 3] = 255
    img = _read(encode_png(px, dpi=110))
    assert img.mode == "RGB" and img.size == (53, 37)
    np.testing.assert_array_equal(np.asarray(img), px[..., :3])
    assert img.info["dpi"] == pytest.approx((110, 110), abs=0.01)


def test_a_transparent_pixel_keeps_the_alpha_channel() -> None:
    px = np.full((8, 5, 4), 200, dtype=np.uint8)
    px[2, 3] = (10, 20, 30, 0)
    img = _read(encode_png(px))
    assert img.mode == "RGBA"
    np.testing.assert_array_equal(np.asarray(img), px)
    assert "dpi" not in img.info


def test_anything_but_rgba_bytes_is_refused() -> None:
    with pytest.raises(ValueError, match="rgba"):
        encode_png(np.zeros((4, 4, 3), dtype=np.uint8))
    with pytest.raises(ValueError, match="rgba"):
        encode_png(np.zeros((4, 4, 4), dtype=np.float32))


@pytest.mark.parametrize("opaque", [True, False])
def test_the_file_is_the_specification_s_layout_byte_for_byte(opaque) -> None:
    """Signature, IHDR, pHYs, one IDAT of the unfiltered rows deflated at the level asked for,
    IEND: built here from the definition, the encoder's file is the same bytes."""
    import struct
    import zlib

    rng = np.random.default_rng(7)
    px = rng.integers(0, 256, size=(29, 41, 4), dtype=np.uint8)
    if opaque:
        px[..., 3] = 255
    channels = 3 if opaque else 4
    raw = b"".join(b"\x00" + px[r, :, :channels].tobytes() for r in range(px.shape[0]))

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    ppm = round(100 / 0.0254)
    want = (b"\x89PNG\r\n\x1a\n"
            + chunk(b"IHDR", struct.pack(">IIBBBBB", 41, 29, 8, 2 if opaque else 6, 0, 0, 0))
            + chunk(b"pHYs", struct.pack(">IIB", ppm, ppm, 1))
            + chunk(b"IDAT", zlib.compress(raw, 3)) + chunk(b"IEND", b""))
    assert encode_png(px, dpi=100, level=3) == want
