"""The film: float RGB per pixel, clamped to 8 bits and written atomically.

Every write goes to a temporary file beside the target and then replaces it
(os.replace is atomic on one file system), so the PNG on disk is always a
complete image: the last good one, or the new one.
"""
import os
import struct
import tempfile
import zlib
from pathlib import Path
from typing import Callable, BinaryIO

import numpy as np
from PIL import Image


def to_8bit(rgb: np.ndarray) -> np.ndarray:
    return (np.clip(rgb, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


def write_png(path: str | Path, rgb: np.ndarray) -> None:
    """Write float RGB (h, w, 3) to `path` atomically."""
    _replace_atomically(path, lambda f: Image.fromarray(to_8bit(rgb), "RGB").save(f, format="PNG"))


class PartialPng:
    """The PNG of a render in progress, rewritten after each band of rows.

    Pillow encodes the whole image on every save: 6-10 ms at 512², 19 times a
    render, which took longer than the tracing of a corpus scene. Finished rows
    never change, so this keeps them deflated: a write deflates only the rows
    added since the last one, then the black rows still to come (on a copy of
    the compressor, so the next band continues the stream), and wraps PNG's
    chunks around the bytes. Rows use PNG's Sub filter (a byte minus the same
    channel of the pixel to its left), about as small as Pillow's adaptive
    filters at this speed. The finished image is written by `write_png`.
    """

    def __init__(self, path: str | Path, width: int, height: int):
        self.path, self.width, self.height = path, width, height
        self.rows = 0
        self._deflate = zlib.compressobj(1)
        self._deflated: list[bytes] = []
        # width, height, 8 bits per channel, truecolour, deflate, filters of type 0, no interlace
        self._header = _PNG_SIGNATURE + _chunk(b"IHDR", struct.pack(">IIBBBBB", width, height,
                                                                    8, 2, 0, 0, 0))

    def add_rows(self, rgb: np.ndarray) -> None:
        """Append the next rows (n, width, 3) of float RGB below those added before."""
        self._deflated.append(self._deflate.compress(_sub_filtered(to_8bit(rgb))))
        self.rows += len(rgb)

    def write(self) -> None:
        """Write the image so far atomically: the rows added, black below them."""
        rest = self._deflate.copy()
        black = bytes((self.height - self.rows) * (3 * self.width + 1))  # filter byte 0, then zeros
        stream = b"".join(self._deflated) + rest.compress(black) + rest.flush()
        png = self._header + _chunk(b"IDAT", stream) + _chunk(b"IEND", b"")
        _replace_atomically(self.path, lambda f: f.write(png))


_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_SUB = 1  # PNG filter type: each byte minus the byte one pixel to the left


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def _sub_filtered(rgb8: np.ndarray) -> bytes:
    """Rows (n, w, 3) of bytes as PNG scanlines: the filter type, then the filtered row."""
    n = rgb8.shape[0]
    row = rgb8.reshape(n, -1)
    lines = np.empty((n, row.shape[1] + 1), np.uint8)
    lines[:, 0] = _SUB
    lines[:, 1:4] = row[:, :3]
    np.subtract(row[:, 3:], row[:, :-3], out=lines[:, 4:])  # modulo 256, as PNG defines it
    return lines.tobytes()


def _replace_atomically(path: str | Path, write: Callable[[BinaryIO], object]) -> None:
    """Run `write` on a temporary file beside `path`, then swap it in; on failure the
    old file stays and the temporary is removed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
