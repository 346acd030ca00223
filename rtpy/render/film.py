"""The film: float RGB per pixel, clamped to 8 bits and written atomically.

Every write goes to a temporary file beside the target and then replaces it
(os.replace is atomic on one file system), so the PNG on disk is always a
complete image: the last good one, or the new one. (A link's target is replaced,
not the link; a device or pipe, which has no file to swap, is written into.)
"""
import os
import shutil
import struct
import tempfile
import zlib
from pathlib import Path
from typing import Callable, BinaryIO

import numpy as np


def to_8bit(rgb: np.ndarray) -> np.ndarray:
    return (np.clip(rgb, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


class ImageNameError(ValueError):
    """A file name rtpy cannot honour: an empty one, another image format's extension."""


# what rtpy writes is PNG: a name that says otherwise would hold PNG bytes under it
OTHER_IMAGE_SUFFIXES = {".jpg", ".jpeg", ".jpe", ".jfif", ".bmp", ".gif", ".tif", ".tiff",
                        ".webp", ".avif", ".heic", ".heif", ".jp2", ".jxl", ".ico", ".ppm",
                        ".pgm", ".pbm", ".pnm", ".tga", ".exr", ".hdr", ".psd", ".dds",
                        ".qoi", ".pdf", ".svg", ".eps", ".ps"}


def check_name(name: str, what: str, png: bool = False) -> None:
    """Refuse, by the name as given (Path drops a trailing '/' and '/.'), an empty
    name (ImageNameError), one that names a folder (IsADirectoryError), and with `png`
    one that ends in another image format's extension (ImageNameError)."""
    if not name:
        raise ImageNameError(f"cannot write {what} to an empty name")
    if name.endswith(("/", os.sep)) or os.path.basename(name) in (".", ".."):
        raise IsADirectoryError(f"cannot write {what} to {name}: it names a folder, not a file")
    suffix = Path(name).suffix
    if png and suffix.lower() in OTHER_IMAGE_SUFFIXES:
        raise ImageNameError(f"cannot write {what} to {name}: rtpy writes PNG images, and "
                             f"{suffix} names another format (use .png)")


def write_png(path: str | Path, rgb: np.ndarray) -> None:
    """Write float RGB (h, w, 3) to `path` atomically."""
    png = PngStream(path, rgb.shape[1], rgb.shape[0])
    png.add_rows(rgb)
    png.write()


class PngStream:
    """A PNG whose rows are deflated as they come; `write` puts the image so far on disk.

    The renderer rewrites its image after every 5% of the rows, 19 times a render.
    Pillow encodes a whole image on each save (6-10 ms at 512², 40 ms at 1024²: more
    than the tracing of a corpus scene, all told), but a finished row never changes.
    So the rows are deflated once, as they are added; a write deflates the black rows
    still to come on a *copy* of the compressor (the stream itself goes on with the
    next rows), and wraps PNG's chunks around the bytes. Rows use PNG's Sub filter (a
    byte minus the same channel one pixel to the left). Once every row is in, a write
    is the finished image. Written here, not left to Pillow, because Pillow (like
    pypng) encodes one whole image per call and cannot append rows to an encoding.
    """

    LEVEL = 3  # zlib level: as fast as level 1 here, files 10-20% smaller

    def __init__(self, path: str | Path, width: int, height: int):
        self.path, self.width, self.height = path, width, height
        self.rows = 0
        self._deflate = zlib.compressobj(self.LEVEL)
        self._deflated: list[bytes] = []
        # width, height, 8 bits per channel, truecolour, deflate, filters of type 0, no interlace
        self._header = _PNG_SIGNATURE + _chunk(b"IHDR", struct.pack(">IIBBBBB", width, height,
                                                                    8, 2, 0, 0, 0))

    def add_rows(self, rgb: np.ndarray) -> None:
        """Append the next rows (n, width, 3) of float RGB below those added before."""
        assert self.rows + len(rgb) <= self.height and rgb.shape[1:] == (self.width, 3)
        if len(rgb):
            self._deflated.append(self._deflate.compress(_sub_filtered(to_8bit(rgb))))
            self.rows += len(rgb)

    def write(self) -> None:
        """Write the image so far atomically: the rows added, black below them."""
        rest = self._deflate.copy()
        black = (self.height - self.rows) * (3 * self.width + 1)  # filter byte 0, then zeros
        zeros = memoryview(bytes(min(black, _ZEROS)))  # (not a 16384² image's 770 MB at once)
        tail = []
        while black > 0:
            tail.append(rest.compress(zeros[:min(black, _ZEROS)]))
            black -= _ZEROS
        stream = b"".join(self._deflated + tail) + rest.flush()
        png = self._header + _chunk(b"IDAT", stream) + _chunk(b"IEND", b"")
        replace_atomically(self.path, lambda f: f.write(png))


_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_ZEROS = 1 << 20  # the black rows still to come are deflated a MiB at a time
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


def is_stream(path: str | Path) -> bool:
    """Is `path` (through any links) a device or a pipe (-o /dev/null, /dev/stdout, a
    FIFO)? Its bytes go straight into it, by the name given: there is no file to swap
    (and /dev/stdout's link resolves to no name at all when it is a pipe)."""
    path = Path(path)
    return path.exists() and not (path.is_file() or path.is_dir())


def _through_link(path: str | Path) -> Path:
    """The file a link at `path` names (the image replaces that file, not the link).
    OSError for a loop of links, whose last link the swap would replace."""
    path = Path(path)
    if not path.is_symlink():
        return path
    target = Path(os.path.realpath(path))
    if target.is_symlink():
        raise OSError(f"{path}: a loop of links")
    return target


def replace_atomically(path: str | Path, write: Callable[[BinaryIO], object]) -> None:
    """Run `write` on a temporary file beside `path`, then swap it in; on failure the
    old file stays and the temporary is removed. A link is followed (the file it names
    is replaced, not the link), and a device or pipe is written into (`is_stream`)."""
    try:
        if is_stream(path):
            with open(path, "wb") as f:
                write(f)
            return
        path = _through_link(path)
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
    except OSError as e:  # (a disk full, a device that refuses: named, not the temporary)
        raise OSError(f"cannot write {path}: {e.strerror or e}") from None


def check_writable(path: str | Path, what: str = "the image") -> None:
    """Fail now, before a render, with what is wrong (OSError), where
    `replace_atomically` would fail only after it, naming its temporary file: a name
    that is a folder, a folder on the way that is a file or a broken link, a name too
    long, a folder where no file can be made. The folders still to make and the
    temporary file are tried inside a scratch folder made in the nearest folder that
    is there, and it is removed: nothing is left behind, and two renders checking
    the same new folder at once do not trip over each other's checks."""
    said = str(path)
    check_name(said, what)
    if is_stream(path):
        if not os.access(path, os.W_OK):
            raise PermissionError(f"cannot write {what} to {said}: Permission denied")
        return
    try:
        path = _through_link(path)
    except OSError as e:
        raise OSError(f"cannot write {what} to {said}: {e}") from None
    if path.is_dir():
        raise IsADirectoryError(f"cannot write {what} to {said}: it is a folder, not a file")
    missing = []
    for folder in (path.parent, *path.parent.parents):  # up to the nearest that is there
        if os.path.lexists(folder):
            break
        missing.append(folder.name)
    if not folder.is_dir():
        kind = "a link to nothing" if not folder.exists() else "a file, not a folder"
        raise NotADirectoryError(f"cannot write {what} to {said}: {folder} is {kind}")
    scratch = None
    try:
        scratch = tempfile.mkdtemp(prefix=".rtpy-check.", dir=folder)
        inner = Path(scratch, *reversed(missing))
        inner.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=inner)
        os.close(fd)
    except OSError as e:
        raise OSError(f"cannot write {what} to {said}: {e.strerror or e}") from None
    finally:
        if scratch is not None:
            shutil.rmtree(scratch, ignore_errors=True)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
