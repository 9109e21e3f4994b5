"""sportscal_ros.image_conversion with real sensor_msgs messages (no ROS graph needed)."""

from __future__ import annotations

import time

import cv2
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import CompressedImage, Image
from std_msgs.msg import Header

from sportscal_ros.image_conversion import (
    SUPPORTED_ENCODINGS,
    ImageConversionError,
    array_to_compressed,
    array_to_image,
    compressed_to_array,
    image_to_array,
)


def _bgr(h=5, w=7, seed=0):
    return np.random.default_rng(seed).integers(0, 256, (h, w, 3), dtype=np.uint8)


def _raw_msg(encoding, height, width, step, data):
    msg = Image()
    msg.encoding = encoding
    msg.height = height
    msg.width = width
    msg.step = step
    msg.data = bytes(data)
    return msg


# ---------------------------------------------------------------- image_to_array


def test_rgb8_is_returned_as_bgr():
    # One red, one green, one blue pixel on the wire in RGB order.
    msg = _raw_msg('rgb8', 1, 3, 9, [255, 0, 0, 0, 255, 0, 0, 0, 255])
    out = image_to_array(msg)
    assert out.shape == (1, 3, 3) and out.dtype == np.uint8
    np.testing.assert_array_equal(out[0], [[0, 0, 255], [0, 255, 0], [255, 0, 0]])


def test_bgr8_and_mono8_values():
    msg = _raw_msg('bgr8', 1, 2, 6, [1, 2, 3, 4, 5, 6])
    np.testing.assert_array_equal(image_to_array(msg), [[[1, 2, 3], [4, 5, 6]]])
    msg = _raw_msg('mono8', 2, 2, 2, [1, 2, 3, 4])
    out = image_to_array(msg)
    assert out.shape == (2, 2)
    np.testing.assert_array_equal(out, [[1, 2], [3, 4]])


@pytest.mark.parametrize('encoding,order', [('rgba8', (2, 1, 0)), ('bgra8', (0, 1, 2))])
def test_alpha_is_dropped(encoding, order):
    bgr = _bgr()
    wire = np.empty(bgr.shape[:2] + (4,), np.uint8)
    for src, dst in enumerate(order):
        wire[:, :, dst] = bgr[:, :, src]
    wire[:, :, 3] = 77
    msg = _raw_msg(encoding, 5, 7, 28, wire.tobytes())
    out = image_to_array(msg)
    assert out.shape == (5, 7, 3)
    np.testing.assert_array_equal(out, bgr)


@pytest.mark.parametrize('encoding,channels', [('bgr8', 3), ('rgb8', 3), ('mono8', 1),
                                               ('rgba8', 4)])
def test_padded_step_is_honoured(encoding, channels):
    h, w, pad = 4, 5, 3
    rng = np.random.default_rng(1)
    rows = rng.integers(0, 256, (h, w * channels), dtype=np.uint8)
    padded = np.concatenate([rows, np.full((h, pad), 0xEE, np.uint8)], axis=1)
    msg = _raw_msg(encoding, h, w, w * channels + pad, padded.tobytes())
    out = image_to_array(msg)
    unpadded = _raw_msg(encoding, h, w, w * channels, rows.tobytes())
    np.testing.assert_array_equal(out, image_to_array(unpadded))
    assert not (out == 0xEE).all()
    assert out.flags.c_contiguous


def test_trailing_bytes_beyond_step_times_height_are_ignored():
    msg = _raw_msg('mono8', 2, 2, 2, [1, 2, 3, 4, 9, 9, 9])
    np.testing.assert_array_equal(image_to_array(msg), [[1, 2], [3, 4]])


def test_result_owns_its_memory():
    msg = array_to_image(_bgr(), 'bgr8')
    out = image_to_array(msg)
    assert out.flags.owndata and out.flags.writeable and out.flags.c_contiguous
    before = out.copy()
    msg.data[0] = (msg.data[0] + 1) % 256  # msg.data is a mutable array.array
    np.testing.assert_array_equal(out, before)
    out[:] = 0  # writable, and does not write through into the message
    assert bytes(msg.data) != bytes(out.tobytes())


@pytest.mark.parametrize('encoding', ['16UC1', 'yuv422', 'BGR8', '', '32FC1', 'bayer_rggb8'])
def test_unknown_encoding_raises(encoding):
    msg = _raw_msg(encoding, 1, 1, 3, [0, 0, 0])
    with pytest.raises(ImageConversionError, match='unsupported image encoding') as info:
        image_to_array(msg)
    assert isinstance(info.value, ValueError)
    assert 'bgr8' in str(info.value)  # tells what is supported


@pytest.mark.parametrize('height,width', [(0, 4), (4, 0), (0, 0)])
def test_zero_size_raises(height, width):
    msg = _raw_msg('bgr8', height, width, width * 3, b'')
    with pytest.raises(ImageConversionError, match='empty image'):
        image_to_array(msg)


def test_short_data_raises():
    msg = _raw_msg('bgr8', 2, 2, 8, bytes(15))  # step*height = 16
    with pytest.raises(ImageConversionError, match=r'15 bytes.*16 needed'):
        image_to_array(msg)


def test_step_smaller_than_row_raises():
    msg = _raw_msg('rgb8', 2, 4, 11, bytes(24))  # 4 px * 3 = 12 > 11
    with pytest.raises(ImageConversionError, match=r'step 11 is smaller than.*12'):
        image_to_array(msg)


def test_error_names_the_frame():
    msg = _raw_msg('nv12', 1, 1, 1, b'\0')
    msg.header.frame_id = 'cam_left'
    with pytest.raises(ImageConversionError, match='cam_left'):
        image_to_array(msg)


# ---------------------------------------------------------------- array_to_image


@pytest.mark.parametrize('encoding', SUPPORTED_ENCODINGS)
def test_round_trip_every_encoding(encoding):
    arr = _bgr(6, 9, seed=3)
    if encoding == 'mono8':
        arr = arr[:, :, 0].copy()
    header = Header()
    header.frame_id = 'broadcast_cam'
    header.stamp.sec = 12
    header.stamp.nanosec = 345
    msg = array_to_image(arr, encoding, header=header)
    assert isinstance(msg, Image)
    channels = {'mono8': 1, 'bgr8': 3, 'rgb8': 3, 'bgra8': 4, 'rgba8': 4}[encoding]
    assert (msg.height, msg.width, msg.step, msg.encoding) == (6, 9, 9 * channels, encoding)
    assert msg.is_bigendian == 0
    assert len(msg.data) == 6 * 9 * channels
    assert msg.header.frame_id == 'broadcast_cam'
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 345)
    np.testing.assert_array_equal(image_to_array(msg), arr)


def test_wire_order_of_rgb8_and_alpha():
    bgr = np.array([[[10, 20, 30]]], np.uint8)
    assert bytes(array_to_image(bgr, 'rgb8').data) == bytes([30, 20, 10])
    assert bytes(array_to_image(bgr, 'bgr8').data) == bytes([10, 20, 30])
    assert bytes(array_to_image(bgr, 'rgba8').data) == bytes([30, 20, 10, 255])
    assert bytes(array_to_image(bgr, 'bgra8').data) == bytes([10, 20, 30, 255])


def test_survives_serialization():
    """What a subscriber gets (deserialized CDR) converts like the original."""
    arr = _bgr(31, 17, seed=5)
    msg = array_to_image(arr, 'rgb8')
    back = deserialize_message(serialize_message(msg), Image)
    np.testing.assert_array_equal(image_to_array(back), arr)
    cmsg = array_to_compressed(arr, quality=95)
    cback = deserialize_message(serialize_message(cmsg), CompressedImage)
    assert cback.format == 'jpeg'
    assert compressed_to_array(cback).shape == arr.shape


def test_non_contiguous_input_is_fine():
    big = _bgr(10, 12, seed=2)
    view = big[::2, 1::2]
    np.testing.assert_array_equal(image_to_array(array_to_image(view, 'bgr8')), view)
    np.testing.assert_array_equal(image_to_array(array_to_image(view, 'rgb8')), view)


def test_single_channel_3d_array_is_mono():
    arr = _bgr()[:, :, :1]
    msg = array_to_image(arr, 'mono8')
    assert msg.step == 7
    np.testing.assert_array_equal(image_to_array(msg), arr[:, :, 0])


@pytest.mark.parametrize('arr,encoding,match', [
    (np.zeros((4, 4), np.uint8), 'bgr8', 'H x W x 3'),
    (np.zeros((4, 4, 3), np.uint8), 'mono8', 'H x W array'),
    (np.zeros((4, 4, 3), np.float32), 'bgr8', 'uint8'),
    (np.zeros((4, 4, 3), np.uint16), 'bgr8', 'uint8'),
    (np.zeros((4, 4, 2), np.uint8), 'bgr8', 'shape'),
    (np.zeros((4, 4, 4), np.uint8), 'bgra8', 'shape'),
    (np.zeros((0, 4, 3), np.uint8), 'bgr8', 'empty'),
    (np.zeros((4, 4, 3), np.uint8), '16UC1', 'unsupported'),
    ([[1, 2], [3, 4]], 'mono8', 'numpy array'),
])
def test_array_to_image_errors(arr, encoding, match):
    with pytest.raises(ImageConversionError, match=match):
        array_to_image(arr, encoding)


# ---------------------------------------------------------------- compressed


def _smooth_bgr(h=48, w=64):
    y, x = np.mgrid[0:h, 0:w]
    return np.stack([x * 255 // w, y * 255 // h, (x + y) * 255 // (w + h)], -1).astype(np.uint8)


def test_jpeg_round_trip():
    arr = _smooth_bgr()
    header = Header()
    header.frame_id = 'cam'
    msg = array_to_compressed(arr, quality=95, header=header)
    assert isinstance(msg, CompressedImage)
    assert msg.format == 'jpeg'
    assert msg.header.frame_id == 'cam'
    assert bytes(msg.data[:3]) == b'\xff\xd8\xff'  # JPEG SOI marker
    out = compressed_to_array(msg)
    assert out.shape == arr.shape and out.dtype == np.uint8
    assert np.abs(out.astype(int) - arr).mean() < 3.0


def test_quality_changes_size():
    arr = _bgr(64, 64, seed=9)
    assert len(array_to_compressed(arr, 20).data) < len(array_to_compressed(arr, 95).data)


def test_mono_jpeg_round_trip():
    arr = _smooth_bgr()[:, :, 1].copy()
    out = compressed_to_array(array_to_compressed(arr))
    assert out.shape == arr.shape
    assert np.abs(out.astype(int) - arr).mean() < 3.0


def test_png_with_alpha_decodes_to_bgr():
    bgra = np.dstack([_smooth_bgr(), np.full((48, 64), 128, np.uint8)])
    ok, png = cv2.imencode('.png', bgra)
    assert ok
    msg = CompressedImage()
    msg.format = 'png'
    msg.data = png.tobytes()
    np.testing.assert_array_equal(compressed_to_array(msg), bgra[:, :, :3])


def test_garbage_compressed_raises():
    msg = CompressedImage()
    msg.format = 'jpeg'
    msg.data = b'this is not an image' * 10
    with pytest.raises(ImageConversionError, match='cannot decode'):
        compressed_to_array(msg)
    msg.data = b''
    with pytest.raises(ImageConversionError, match='no data'):
        compressed_to_array(msg)


def test_sixteen_bit_png_is_refused():
    ok, png = cv2.imencode('.png', np.full((4, 4), 1000, np.uint16))
    assert ok
    msg = CompressedImage()
    msg.format = 'png'
    msg.data = png.tobytes()
    with pytest.raises(ImageConversionError, match='8-bit'):
        compressed_to_array(msg)


@pytest.mark.parametrize('quality', [-1, 101, 90.0, True, '90', None])
def test_bad_quality_raises(quality):
    with pytest.raises(ImageConversionError, match='quality'):
        array_to_compressed(_bgr(), quality=quality)


# ---------------------------------------------------------------- speed


@pytest.mark.parametrize('encoding', ['bgr8', 'rgb8'])
def test_1280x720_round_trip_is_fast(encoding):
    """DESIGN.md: writing msg.data from an ndarray costs ~100 ms/frame; bytes must be used."""
    arr = _bgr(720, 1280, seed=11)
    times = []
    for _ in range(7):
        t0 = time.perf_counter()
        out = image_to_array(array_to_image(arr, encoding))
        times.append(time.perf_counter() - t0)
    np.testing.assert_array_equal(out, arr)
    median_ms = sorted(times)[len(times) // 2] * 1e3
    assert median_ms < 20.0, f'{encoding} round trip took {median_ms:.1f} ms (median of 7)'
