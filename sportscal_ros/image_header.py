"""Image size a compressed frame declares, read from its header before anything is decoded.

A PNG or JPEG of a few hundred kB can declare 20000 x 20000 px; ``cv2.imdecode`` would
allocate and fill all of it (0.4-3 GB) before any size check could refuse it. These parsers
read only the header (PNG: the IHDR chunk; JPEG: the segments up to the first SOFn frame
header), through a memoryview, so checking a frame costs microseconds and allocates nothing.
"""
from __future__ import annotations

import struct

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
JPEG_SOI = b"\xff\xd8"
MAX_JPEG_SEGMENTS = 1000
"""JPEG segments walked looking for the frame header before giving up."""
# SOF0..SOF15 carry the frame size; 0xC4 (DHT), 0xC8 (JPG) and 0xCC (DAC) share the range
_JPEG_SOF = frozenset(range(0xC0, 0xD0)) - {0xC4, 0xC8, 0xCC}
_JPEG_STANDALONE = frozenset(range(0xD0, 0xD8)) | {0x01}  # RSTn, TEM: no length field


class ImageHeaderError(ValueError):
    """A header that cannot be read (not PNG/JPEG, cut short, no frame header)."""


def image_format(data) -> str | None:
    """``"png"``, ``"jpeg"`` or None, from the first bytes."""
    head = bytes(memoryview(data)[:8])
    if head == PNG_SIGNATURE:
        return "png"
    if head[:2] == JPEG_SOI:
        return "jpeg"
    return None


def declared_size(data) -> tuple[int, int]:
    """(width, height) in px that a PNG or JPEG declares in its header.

    Raises:
        ImageHeaderError: neither PNG nor JPEG, or the header is cut short or malformed.
    """
    view = memoryview(data).cast("B")
    kind = image_format(view)
    if kind == "png":
        return _png_size(view)
    if kind == "jpeg":
        return _jpeg_size(view)
    raise ImageHeaderError("not a PNG or JPEG image (unknown signature)")


def _png_size(view: memoryview) -> tuple[int, int]:
    if len(view) < 24 or bytes(view[12:16]) != b"IHDR":
        raise ImageHeaderError("PNG without an IHDR header chunk")
    width, height = struct.unpack_from(">II", view, 16)
    return width, height


def _jpeg_size(view: memoryview) -> tuple[int, int]:
    pos, n = 2, len(view)
    for _ in range(MAX_JPEG_SEGMENTS):
        if pos >= n or view[pos] != 0xFF:
            break
        while pos < n and view[pos] == 0xFF:  # a marker, maybe after fill bytes
            pos += 1
        if pos >= n:
            break
        marker = view[pos]
        pos += 1
        if marker in _JPEG_STANDALONE:
            continue
        if marker in (0xD9, 0xDA) or pos + 2 > n:  # EOI or scan data before a frame header
            break
        (length,) = struct.unpack_from(">H", view, pos)
        if marker in _JPEG_SOF:
            if length < 7 or pos + 7 > n:
                break
            height, width = struct.unpack_from(">HH", view, pos + 3)
            return width, height
        if length < 2:
            break
        pos += length
    raise ImageHeaderError("JPEG without a readable frame header (SOFn)")
