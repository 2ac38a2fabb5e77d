"""The depth PNG read row by row (frontend/video/depth_png.py, issue 25): against PNG files
encoded here by hand (PNG specification: signature, IHDR, IDAT of zlib-compressed filtered
scanlines, IEND, each chunk with its CRC-32) and against OpenCV's writer."""

import struct
import zlib

import numpy as np
import pytest

from frontend.video.depth_png import read_png_depth_rows
from frontend.video.landmarks import depth_at

H, W = 7, 5


def _chunk(kind: bytes, body: bytes) -> bytes:
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))


def _png(image, filters, bit_depth=16):
    """A greyscale PNG of ``image`` (H, W) uint16 whose row i is filtered by ``filters[i]``:
    0 None, 1 Sub (each byte minus the byte 2 to its left), 2 Up (minus the byte above)."""
    h, w = image.shape
    raw = image.astype(">u2").view(np.uint8).reshape(h, 2 * w).astype(int)
    lines = []
    for i, f in enumerate(filters):
        row = raw[i].copy()
        if f == 1:
            row[2:] -= raw[i, :-2]
        elif f == 2:
            row -= raw[i - 1] if i > 0 else 0
        lines.append(bytes([f]) + bytes((row % 256).astype(np.uint8)))
    ihdr = struct.pack(">IIBBBBB", w, h, bit_depth, 0, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", ihdr) + _chunk(b"IDAT", zlib.compress(b"".join(lines)))
            + _chunk(b"IEND", b""))


def _image(seed=0):
    return np.random.default_rng(seed).integers(0, 65536, (H, W)).astype(np.uint16)


def _never():
    raise AssertionError("the whole image was decoded")


def test_rows_filtered_none_and_sub_are_read_alone(tmp_path):
    image = _image()
    path = tmp_path / "d.png"
    path.write_bytes(_png(image, [0, 1, 1, 0, 1, 0, 1]))
    reader = read_png_depth_rows(path, (H, W), _never)
    assert reader.shape == (H, W)
    np.testing.assert_array_equal(reader.rows([1, 3, 6]), image[[1, 3, 6]])
    np.testing.assert_array_equal(reader.rows(np.arange(H)), image)


def test_a_row_filtered_up_needs_the_whole_image(tmp_path):
    """Row 4 is filtered Up: it depends on row 3, so the image is decoded whole, once."""
    image = _image(1)
    path = tmp_path / "d.png"
    path.write_bytes(_png(image, [0, 1, 1, 1, 2, 1, 1]))
    calls = []
    reader = read_png_depth_rows(path, (H, W), lambda: calls.append(1) or image)
    np.testing.assert_array_equal(reader.rows([0, 1]), image[[0, 1]])
    assert calls == []
    np.testing.assert_array_equal(reader.rows([4]), image[[4]])
    np.testing.assert_array_equal(reader.rows([5, 6]), image[[5, 6]])
    assert calls == [1]


def test_other_images_are_left_to_opencv_and_damage_is_an_error(tmp_path):
    """An 8-bit PNG, another size or a TIFF: None (cv2.imread's path and its checks); a header
    or a byte of the image data changed: ValueError naming the file."""
    image = _image(2)
    eight = tmp_path / "eight.png"
    rows8 = b"".join(b"\x00" + bytes(W) for _ in range(H))
    eight.write_bytes(b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", struct.pack(">IIBBBBB", W, H, 8, 0, 0, 0, 0))
                      + _chunk(b"IDAT", zlib.compress(rows8)) + _chunk(b"IEND", b""))
    assert read_png_depth_rows(eight, (H, W), _never) is None
    relabelled = tmp_path / "relabelled.png"    # the header changed under its CRC
    relabelled.write_bytes(_png(image, [0] * H).replace(struct.pack(">IIBBBBB", W, H, 16, 0, 0, 0, 0),
                                                        struct.pack(">IIBBBBB", W, H, 8, 0, 0, 0, 0)))
    with pytest.raises(ValueError, match="CRC"):
        read_png_depth_rows(relabelled, (H, W), _never)
    good = tmp_path / "good.png"
    good.write_bytes(_png(image, [1] * H))
    assert read_png_depth_rows(good, (H + 1, W), _never) is None
    tiff = tmp_path / "d.tif"
    tiff.write_bytes(b"II*\x00" + bytes(16))
    assert read_png_depth_rows(tiff, (H, W), _never) is None
    data = bytearray(good.read_bytes())
    start = data.index(b"IDAT") + 4
    data[start + 5] ^= 0xFF
    bad = tmp_path / "bad.png"
    bad.write_bytes(bytes(data))
    with pytest.raises(ValueError, match=f"^{bad}: not a readable image"):
        read_png_depth_rows(bad, (H, W), _never)


def test_opencvs_png_and_the_depth_windows(tmp_path):
    """A 16-bit PNG written by OpenCV (the renderer's and most tools' writer): the depth
    windows read through the row reader are those of the whole image."""
    cv2 = pytest.importorskip("cv2")
    rng = np.random.default_rng(3)
    image = np.full((72, 128), 600, np.uint16)
    image[20:40, 30:70] = rng.integers(400, 450, (20, 40))
    image[50:, :10] = 0                                     # no return
    path = tmp_path / "d.png"
    assert cv2.imwrite(str(path), image)
    reader = read_png_depth_rows(path, image.shape, lambda: cv2.imread(str(path), cv2.IMREAD_UNCHANGED))
    np.testing.assert_array_equal(reader.rows(np.arange(72)), image)
    uv = np.array([[35.2, 25.7], [0.4, 71.0], [127.6, 0.2], [-3.0, 10.0], [64.0, 36.0]])
    np.testing.assert_array_equal(depth_at(reader, uv, 5, 0.001), depth_at(image, uv, 5, 0.001))


def test_without_libdeflate_the_standard_zlib_inflates(tmp_path, monkeypatch):
    """The ``deflate`` package missing: the same rows through the standard library's zlib;
    a file gone since it was listed: ValueError naming it."""
    from frontend.video import depth_png
    monkeypatch.setattr(depth_png, "_inflate_exact", None)
    image = _image(4)
    path = tmp_path / "d.png"
    path.write_bytes(_png(image, [1, 0, 1, 1, 0, 1, 1]))
    np.testing.assert_array_equal(read_png_depth_rows(path, (H, W), _never).rows([2, 5]), image[[2, 5]])
    with pytest.raises(ValueError, match=f"^{tmp_path / 'gone.png'}: not a readable image"):
        read_png_depth_rows(tmp_path / "gone.png", (H, W), _never)
