"""RGB PNG files of the plots, written with zlib alone.

Why not Pillow (what ``savefig`` and the plots used before): at any compression level it
tries the five PNG row filters on every row, which took three times as long as the
compression itself on the plots of ``seahinf synth`` (benchmarks/process_bench.py). The
plots are mostly flat colour, which zlib compresses well without filtering: unfiltered rows
at ``COMPRESSION`` 3 encode about 3 times faster than Pillow at its level 1, into files
about as large (2 % larger on the paper's case). The format is the W3C's *Portable Network
Graphics (PNG) Specification (Second Edition)*, ISO/IEC 15948:2003: the signature, then
the IHDR, pHYs, IDAT and IEND chunks, each with its CRC-32.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

COMPRESSION = 3
"""zlib level: 1 is as fast and 5 % larger, 6 twice as slow and 15 % smaller."""
SIGNATURE = b"\x89PNG\r\n\x1a\n"
INCHES_PER_METRE = 1 / 0.0254
PIXEL = np.dtype((np.void, 3))
"""One RGB pixel as a single item of 3 bytes."""


def write_png(path: Path, pixels: np.ndarray, dpi: float) -> Path:
    """Write ``pixels`` (rows x columns x RGB, uint8) to ``path`` as a PNG of ``dpi``.

    ``pixels`` may be a view with a row or pixel stride of its own (e.g. the RGB of an RGBA
    buffer), as long as each pixel's 3 bytes are adjacent.

    The resolution goes into the pHYs chunk (pixels per metre), as Pillow writes it.
    """
    height, width, _ = pixels.shape
    rows = np.empty((height, 1 + 3 * width), dtype=np.uint8)
    rows[:, 0] = 0  # a 0 byte per row: no filter
    # Each pixel's 3 bytes copied as one item (a view of RGBA drops the alpha in the copy):
    # 3 to 4 times faster than byte by byte.
    rows[:, 1:].view(PIXEL)[...] = pixels.view(PIXEL)[..., 0]
    per_metre = round(dpi * INCHES_PER_METRE)
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)  # 8-bit RGB, not interlaced
    Path(path).write_bytes(
        SIGNATURE
        + _chunk(b"IHDR", header)
        + _chunk(b"pHYs", struct.pack(">IIB", per_metre, per_metre, 1))
        + _chunk(b"IDAT", zlib.compress(rows, COMPRESSION))
        + _chunk(b"IEND", b"")
    )
    return path


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
