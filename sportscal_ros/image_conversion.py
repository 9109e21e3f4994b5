"""numpy <-> sensor_msgs/Image and sensor_msgs/CompressedImage, without cv_bridge.

Conventions (the same as OpenCV and sportscal_core):

* colour arrays are ``H x W x 3`` BGR ``uint8``; mono arrays are ``H x W`` ``uint8``;
* :func:`image_to_array` always returns a new C-contiguous array that owns its memory (never a
  view into ``msg.data``, which rclpy hands out as a mutable ``array.array``);
* :func:`array_to_image` takes such a BGR/mono array and writes the requested wire encoding,
  so ``image_to_array(array_to_image(a, enc))`` gives back ``a`` for every encoding
  (``rgb8``/``rgba8`` are channel-swapped on the way out, alpha is written as 255 and dropped
  on the way in).

Speed: ``msg.data = arr.tobytes()`` takes ~3 ms for a 1280x720 bgr8 frame; assigning an
ndarray or memoryview goes element by element (~150-200 ms). Reading uses ``np.frombuffer``.
"""

from __future__ import annotations

import cv2
import numpy as np
from sensor_msgs.msg import CompressedImage, Image

from sportscal_core.detect.base import MAX_SIDE
from sportscal_ros.image_header import ImageHeaderError, declared_size

__all__ = [
    'ImageConversionError',
    'SUPPORTED_ENCODINGS',
    'image_to_array',
    'array_to_image',
    'compressed_to_array',
    'array_to_compressed',
]

# encoding -> (channels, order of B, G, R within a pixel; None for mono)
_LAYOUTS = {
    'mono8': (1, None),
    'bgr8': (3, (0, 1, 2)),
    'rgb8': (3, (2, 1, 0)),
    'bgra8': (4, (0, 1, 2)),
    'rgba8': (4, (2, 1, 0)),
}
SUPPORTED_ENCODINGS = tuple(_LAYOUTS)


class ImageConversionError(ValueError):
    """A message or array that cannot be converted; the message says why."""


def _describe(msg) -> str:
    frame = getattr(getattr(msg, 'header', None), 'frame_id', '')
    return f" (frame_id '{frame}')" if frame else ''


def image_to_array(msg: Image) -> np.ndarray:
    """Decode a sensor_msgs/Image into BGR ``H x W x 3`` or mono ``H x W`` ``uint8``.

    Supports mono8, bgr8, rgb8, bgra8 and rgba8 (alpha dropped). Row padding (``step`` larger
    than ``width * channels``) is honoured; ``is_bigendian`` is irrelevant for 8-bit data.

    Raises:
        ImageConversionError: unknown encoding, zero width/height, ``step`` smaller than
            ``width * channels``, or ``data`` shorter than ``step * height``.
    """
    encoding = msg.encoding
    if encoding not in _LAYOUTS:
        raise ImageConversionError(
            f"unsupported image encoding '{encoding}'{_describe(msg)}; "
            f"supported: {', '.join(SUPPORTED_ENCODINGS)}")
    channels, order = _LAYOUTS[encoding]
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    if height <= 0 or width <= 0:
        raise ImageConversionError(
            f'empty image {width}x{height} ({encoding}){_describe(msg)}')
    row_bytes = width * channels
    if step < row_bytes:
        raise ImageConversionError(
            f'step {step} is smaller than width*channels = {width}*{channels} = {row_bytes} '
            f'({encoding}){_describe(msg)}')
    needed = step * height
    size = len(msg.data)
    if size < needed:
        raise ImageConversionError(
            f'image data has {size} bytes, step*height = {step}*{height} = {needed} needed '
            f'({width}x{height} {encoding}){_describe(msg)}')

    flat = np.frombuffer(msg.data, dtype=np.uint8, count=needed)
    rows = flat.reshape(height, step)[:, :row_bytes]  # a view; drops row padding
    if channels == 1:
        return np.array(rows, dtype=np.uint8, order='C', copy=True)
    pixels = rows.reshape(height, width, channels)
    if order == (0, 1, 2):
        return np.array(pixels[:, :, :3], dtype=np.uint8, order='C', copy=True)
    out = np.empty((height, width, 3), dtype=np.uint8)
    for dst, src in enumerate(order):  # per-channel copies: ~3x faster than pixels[..., ::-1]
        out[:, :, dst] = pixels[:, :, src]
    return out


def _check_array(arr, what: str) -> np.ndarray:
    if not isinstance(arr, np.ndarray):
        raise ImageConversionError(f'{what}: expected a numpy array, got {type(arr).__name__}')
    if arr.dtype != np.uint8:
        raise ImageConversionError(f'{what}: expected dtype uint8, got {arr.dtype}')
    if arr.ndim == 3 and arr.shape[2] == 1:
        arr = arr[:, :, 0]
    if not (arr.ndim == 2 or (arr.ndim == 3 and arr.shape[2] == 3)):
        raise ImageConversionError(
            f'{what}: expected H x W (mono) or H x W x 3 (BGR), got shape {arr.shape}')
    if arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ImageConversionError(f'{what}: empty image of shape {arr.shape}')
    return arr


def array_to_image(arr: np.ndarray, encoding: str, header=None) -> Image:
    """Encode a BGR ``H x W x 3`` or mono ``H x W`` ``uint8`` array as a sensor_msgs/Image.

    ``encoding`` is the wire layout: mono8 needs a mono array; bgr8, rgb8, bgra8 and rgba8
    need a BGR array (converted as needed, alpha = 255). ``step`` is ``width * channels`` (no
    padding). ``header`` (a std_msgs/Header, e.g. the input frame's) is set when given.
    """
    if encoding not in _LAYOUTS:
        raise ImageConversionError(
            f"unsupported image encoding '{encoding}'; supported: {', '.join(SUPPORTED_ENCODINGS)}")
    arr = _check_array(arr, f'array_to_image({encoding})')
    channels, order = _LAYOUTS[encoding]
    height, width = arr.shape[:2]
    if channels == 1:
        if arr.ndim != 2:
            raise ImageConversionError(
                f'mono8 needs an H x W array, got shape {arr.shape}; convert with '
                f'cv2.cvtColor(arr, cv2.COLOR_BGR2GRAY) first')
        wire = arr
    else:
        if arr.ndim != 3:
            raise ImageConversionError(
                f'{encoding} needs an H x W x 3 BGR array, got shape {arr.shape}; convert with '
                f'cv2.cvtColor(arr, cv2.COLOR_GRAY2BGR) first')
        if order == (0, 1, 2) and channels == 3:
            wire = arr
        else:
            wire = np.empty((height, width, channels), dtype=np.uint8)
            for src, dst in enumerate(order):
                wire[:, :, dst] = arr[:, :, src]
            if channels == 4:
                wire[:, :, 3] = 255

    msg = Image()
    if header is not None:
        msg.header = header
    msg.height = int(height)
    msg.width = int(width)
    msg.encoding = encoding
    msg.is_bigendian = 0
    msg.step = int(width * channels)
    msg.data = wire.tobytes()  # bytes: fast path (an ndarray/memoryview costs ~100x more)
    return msg


def compressed_to_array(msg: CompressedImage, max_side: int = MAX_SIDE) -> np.ndarray:
    """Decode a sensor_msgs/CompressedImage (JPEG or PNG, the formats image_transport sends).

    Returns BGR ``H x W x 3`` for colour images (alpha dropped) and ``H x W`` for grayscale
    ones, ``uint8``. The size the header declares is read first (:mod:`.image_header`): a
    frame wider or taller than ``max_side`` px (the detector's limit, 8192) is refused before
    anything is decoded, so a decompression bomb costs microseconds, not gigabytes.
    Raises ImageConversionError on empty data, another format, a header that cannot be read,
    a declared size over the limit, undecodable data, or images that are not 8-bit.
    """
    size = len(msg.data)
    if size == 0:
        raise ImageConversionError(
            f"compressed image has no data (format '{msg.format}'){_describe(msg)}")
    try:
        width, height = declared_size(msg.data)
    except ImageHeaderError as exc:
        raise ImageConversionError(
            f"cannot decode compressed image of {size} bytes (format '{msg.format}')"
            f"{_describe(msg)}: {exc}") from None
    if width > max_side or height > max_side:
        raise ImageConversionError(
            f"compressed image too large: its header declares {width}x{height} px, more "
            f"than {max_side} px a side (format '{msg.format}', {size} bytes){_describe(msg)};"
            " refused before decoding")
    buf = np.frombuffer(msg.data, dtype=np.uint8)
    img = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
    if img is None:
        raise ImageConversionError(
            f"cannot decode compressed image of {size} bytes (format '{msg.format}')"
            f'{_describe(msg)}: not a valid JPEG/PNG/... image')
    if img.dtype != np.uint8:
        raise ImageConversionError(
            f"compressed image is {img.dtype}, only 8-bit images are supported "
            f"(format '{msg.format}'){_describe(msg)}")
    if img.ndim == 3 and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    elif img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    return np.ascontiguousarray(img)


def array_to_compressed(arr: np.ndarray, quality: int = 90, header=None) -> CompressedImage:
    """JPEG-encode a BGR ``H x W x 3`` or mono ``H x W`` ``uint8`` array (format ``jpeg``)."""
    if isinstance(quality, bool) or not isinstance(quality, (int, np.integer)) \
            or not 0 <= quality <= 100:
        raise ImageConversionError(f'JPEG quality must be an integer in 0..100, got {quality!r}')
    arr = _check_array(arr, 'array_to_compressed')
    ok, encoded = cv2.imencode('.jpg', arr, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise ImageConversionError(f'JPEG encoding failed for an array of shape {arr.shape}')
    msg = CompressedImage()
    if header is not None:
        msg.header = header
    msg.format = 'jpeg'
    msg.data = encoded.tobytes()
    return msg
