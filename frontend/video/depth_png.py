"""A 16-bit PNG depth image read for its depth windows only: inflated whole, unfiltered row by row.

The depth path needs the depth at 9 landmarks, a few-pixel window each: at 720p about 45 of
the image's 720 rows. Decoding the whole PNG (libpng through ``cv2.imread``) is mostly
zlib's inflate (docs/video.md: 8-9 of 10 ms a frame, one core): a 16-bit depth image of a
scene with large flat areas compresses 190 to 1 and inflates at about 200 MB/s. Here the
PNG's data is inflated by libdeflate (the ``deflate`` package of the video extra; about 40
times faster on these files; the standard library's zlib where it is missing) and only the
rows asked for are unfiltered, which is exact for rows whose filter type is None or Sub
(each such row depends on itself only, PNG specification section 9.2). A row filtered Up,
Average or Paeth depends on the row above it: the image is then decoded whole by OpenCV, once.

Only non-interlaced, 16-bit, single-channel (greyscale) PNGs are read so; anything else
(TIFF, 8-bit, colour, interlaced) goes to ``cv2.imread`` and its checks
(:func:`~frontend.video.extract.read_depth_counts`).
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

try:                                  # libdeflate: the video extra's
    from deflate import zlib_decompress as _inflate_exact
except ImportError:                   # tests/test_video_depth_png.py runs this path too
    _inflate_exact = None

SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: the PNG filter types whose row is unfiltered from itself alone (None, Sub)
_SELF_CONTAINED = (0, 1)


def _inflate(data: bytes, size: int) -> bytes:
    """The zlib stream ``data`` inflated; ValueError unless it holds exactly ``size`` bytes
    (its Adler-32 checked)."""
    try:
        raw = _inflate_exact(data, size) if _inflate_exact is not None else zlib.decompress(data)
    except Exception as e:            # deflate.DeflateError, zlib.error
        raise ValueError(f"its image data does not inflate ({e})") from None
    if len(raw) != size:
        raise ValueError(f"its image data inflates to {len(raw)} bytes, the header implies {size}")
    return raw


def parse_png_header(data: bytes):
    """``(width, height, bit_depth, colour_type, interlace, idat)`` of a PNG file's bytes
    (``idat``: the concatenated IDAT chunks, every chunk's CRC checked), or None when ``data``
    is not a PNG. ValueError for a PNG whose chunks are cut short or fail their CRC."""
    if not data.startswith(SIGNATURE):
        return None
    pos, header, idat = len(SIGNATURE), None, []
    while pos + 12 <= len(data):
        (n,) = struct.unpack_from(">I", data, pos)
        kind = data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + n]
        if len(body) != n or pos + 12 + n > len(data):
            raise ValueError(f"its {kind.decode('latin-1')!r} chunk is cut short")
        (crc,) = struct.unpack_from(">I", data, pos + 8 + n)
        if zlib.crc32(kind + body) != crc:
            raise ValueError(f"its {kind.decode('latin-1')!r} chunk fails its CRC")
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
        pos += 12 + n
    if header is None or not idat:
        raise ValueError("no IHDR or no IDAT chunk")
    width, height, depth, colour, _, _, interlace = header
    return width, height, depth, colour, interlace, b"".join(idat)


class PngDepthRows:
    """A non-interlaced 16-bit greyscale PNG, inflated, whose rows are unfiltered on demand:
    ``shape`` (H, W) and ``rows(indices)`` (len, W) uint16, the counts as stored (the PNG's
    big-endian samples). See the module's docstring."""

    def __init__(self, width: int, height: int, idat: bytes, decode_whole):
        self.shape = (height, width)
        self._stride = 1 + 2 * width
        self._raw = np.frombuffer(_inflate(idat, height * self._stride), np.uint8).reshape(height, self._stride)
        self._decode_whole = decode_whole     # () -> (H, W) the image, for rows that need their predecessor
        self._whole = None

    def rows(self, indices) -> np.ndarray:
        """(len(indices), W) uint16: the image's rows ``indices`` (ints in [0, H))."""
        indices = np.asarray(indices, dtype=int)
        block = self._raw[indices]
        if self._whole is None and not np.isin(block[:, 0], _SELF_CONTAINED).all():
            self._whole = self._decode_whole()
        if self._whole is not None:
            return self._whole[indices]
        samples = block[:, 1:].reshape(len(indices), -1, 2)       # (n, W, 2): high byte, low byte
        sub = block[:, 0] == 1
        if sub.any():   # Sub: each byte adds the byte one sample (2 bytes) to its left, modulo 256
            samples = samples.copy()
            samples[sub] = np.cumsum(samples[sub], axis=1, dtype=np.uint8)
        return samples[..., 0].astype(np.uint16) << 8 | samples[..., 1]


def read_png_depth_rows(path, shape, decode_whole):
    """A :class:`PngDepthRows` of the file ``path`` when it is a non-interlaced 16-bit
    greyscale PNG of ``shape`` (H, W), else None (another format, or a PNG for
    ``cv2.imread`` and its checks). ValueError naming the file when its data is damaged.
    ``decode_whole``: () -> (H, W), the whole image decoded otherwise (for rows filtered
    Up, Average or Paeth)."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        raise ValueError(f"{path}: not a readable image ({e.strerror or e})") from None
    try:
        header = parse_png_header(data)
        if header is None:
            return None
        width, height, depth, colour, interlace, idat = header
        if (depth, colour, interlace) != (16, 0, 0) or (height, width) != tuple(shape):
            return None
        return PngDepthRows(width, height, idat, decode_whole)
    except ValueError as e:
        raise ValueError(f"{path}: not a readable image ({e})") from None
