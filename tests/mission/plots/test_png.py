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
