"""The film: float RGB per pixel, clamped to 8 bits and written atomically.

Every write goes to a temporary file beside the target and then replaces it
(os.replace is atomic on one file system), so the PNG on disk is always a
complete image: the last good one, or the new one.
"""
import os
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image


def to_8bit(rgb: np.ndarray) -> np.ndarray:
    return (np.clip(rgb, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


def write_png(path: str | Path, rgb: np.ndarray, fast: bool = False) -> None:
    """Write float RGB (h, w, 3) to `path` atomically; `fast` trades size for speed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            Image.fromarray(to_8bit(rgb), "RGB").save(f, format="PNG",
                                                      compress_level=1 if fast else 6)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
