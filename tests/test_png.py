"""PNG files written with zlib alone. Oracle: Pillow's decoder (pixels and resolution)."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from sea_hinf.outputs.png import write_png

RNG = np.random.default_rng(12)
PICTURES = [  # (pixels, dpi)
    (np.zeros((1, 1, 3), dtype=np.uint8), 72.0),
    (np.full((5, 3, 3), 255, dtype=np.uint8), 120.0),
    (RNG.integers(0, 256, size=(37, 61, 3), dtype=np.uint8), 120.0),  # noise: every byte value
    (np.repeat(np.arange(256, dtype=np.uint8)[:, None, None], 3, axis=2)[:, [0] * 9], 300.0),
    (RNG.integers(0, 256, size=(23, 41, 4), dtype=np.uint8)[..., :3], 120.0),  # RGBA's RGB view
    (RNG.integers(0, 256, size=(30, 50, 3), dtype=np.uint8)[::3, 1::2], 96.0),  # strided rows
]


@pytest.mark.parametrize(("pixels", "dpi"), PICTURES)
def test_pillow_reads_back_the_pixels_and_resolution(tmp_path, pixels, dpi):
    path = write_png(tmp_path / "p.png", pixels, dpi)
    with Image.open(path) as image:
        assert image.mode == "RGB"
        np.testing.assert_array_equal(np.asarray(image), pixels)
        # stored in whole pixels per metre: to half of one, 0.0127 dpi
        assert image.info["dpi"] == pytest.approx((dpi, dpi), abs=0.0127)
