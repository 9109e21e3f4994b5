"""Compressed frames are sized from their header before decoding: decompression bombs are
refused in microseconds without allocating their pixels; real frames still decode."""
from __future__ import annotations

import struct
import time
import tracemalloc
import zlib

import cv2
import numpy as np
import pytest

from sportscal_ros.image_header import ImageHeaderError, declared_size


def _png_bomb(side: int) -> bytes:
    """A real PNG of side x side grey zeros: a few hundred kB that inflate to side^2 bytes."""
    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + \
            struct.pack(">I", zlib.crc32(kind + body))
    comp = zlib.compressobj(9)
    row = bytes(side + 1)  # filter byte + one row
    idat = b"".join(comp.compress(row) for _ in range(side)) + comp.flush()
    header = struct.pack(">IIBBBBB", side, side, 8, 0, 0, 0, 0)  # 8-bit grey
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", idat)
            + chunk(b"IEND", b""))


def _jpeg_declaring(width: int, height: int) -> bytes:
    """A valid small JPEG whose frame header (SOF0) is patched to declare width x height."""
    ok, jpg = cv2.imencode(".jpg", np.zeros((64, 64, 3), np.uint8))
    data = bytearray(jpg.tobytes())
    sof = data.index(b"\xff\xc0")
    struct.pack_into(">HH", data, sof + 5, height, width)
    return bytes(data)


def _msg(data: bytes, fmt: str):
    from sensor_msgs.msg import CompressedImage
    m = CompressedImage()
    m.format, m.data = fmt, data
    return m


def _refusal(msg, runs: int = 20):
    """(median and slowest seconds, peak Python bytes allocated, error text) of refusing msg
    with compressed_to_array (timed without tracemalloc, allocation measured once with it)."""
    from sportscal_ros.image_conversion import ImageConversionError, compressed_to_array
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        with pytest.raises(ImageConversionError) as err:
            compressed_to_array(msg)
        times.append(time.perf_counter() - t0)
    tracemalloc.start()
    with pytest.raises(ImageConversionError):
        compressed_to_array(msg)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return float(np.median(times)), max(times), peak, str(err.value)


def test_bombs_are_refused_before_decoding():
    png = _png_bomb(20000)
    jpeg = _jpeg_declaring(60000, 60000)
    assert declared_size(png) == (20000, 20000) and declared_size(jpeg) == (60000, 60000)
    medians, slowest = [], 0.0
    for data, fmt in ((png, "png"), (jpeg, "jpeg")):
        median, worst, peak, text = _refusal(_msg(data, fmt))
        medians.append(median)
        slowest = max(slowest, worst)
        assert "too large" in text and "refused before decoding" in text, text
        assert median <= 0.005, median
        assert peak < 100_000, peak  # no pixel buffer (20000^2 = 400 MB)
    print(f"\nbombs refused: PNG {len(png) / 1e3:.0f} kB declaring 20000x20000 and JPEG "
          f"{len(jpeg) / 1e3:.1f} kB declaring 60000x60000: median "
          f"{max(medians) * 1e3:.3f} ms, slowest of 20 {slowest * 1e3:.3f} ms, "
          "no pixel buffer allocated")
    from sportscal_ros.node_common import classify_image_error
    assert classify_image_error(text) == "too_large"


def test_frames_within_the_limit_still_decode():
    from sportscal_ros.image_conversion import compressed_to_array
    img = np.random.default_rng(0).integers(0, 256, (72, 128, 3), dtype=np.uint8)
    for ext, fmt in ((".png", "png"), (".jpg", "jpeg")):
        ok, enc = cv2.imencode(ext, img)
        data = enc.tobytes()
        assert declared_size(data) == (128, 72)
        out = compressed_to_array(_msg(data, fmt))
        assert out.shape == (72, 128, 3)
    ok, prog = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_PROGRESSIVE, 1])
    assert declared_size(prog.tobytes()) == (128, 72)  # SOF2


@pytest.mark.parametrize("data", [b"GIF89a" + bytes(100), b"\xff\xd8\xff\xe0\x00\x10JFIF",
                                  b"\x89PNG\r\n\x1a\n\x00\x00", b"\xff\xd8" + b"\xff" * 50])
def test_unreadable_headers_are_refused(data):
    from sportscal_ros.image_conversion import ImageConversionError, compressed_to_array
    with pytest.raises(ImageHeaderError):
        declared_size(data)
    with pytest.raises(ImageConversionError, match="cannot decode"):
        compressed_to_array(_msg(data, "jpeg"))
