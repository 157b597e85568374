"""Raster images (the projector's input image and the warped output) through OpenCV.

Figures drawn with matplotlib are saved by :mod:`projscore.report`; these are
the pixel arrays a command reads and writes as they are.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ..errors import InputError
from . import write_bytes_atomic


def read_image(path: str | Path) -> np.ndarray:
    """(H, W, 3) uint8 BGR pixels of an image file (PNG, JPEG ...)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: file not found")
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise InputError(f"{path}: not a readable image")
    return img


def png_bytes(image: np.ndarray) -> bytes:
    """The PNG encoding of an (H, W) or (H, W, 3|4) uint8 array (OpenCV's defaults: same pixels, same bytes)."""
    ok, buf = cv2.imencode(".png", image)
    if not ok:
        raise ValueError(f"could not encode a PNG of shape {image.shape}, dtype {image.dtype}")
    return buf.tobytes()


def write_png(path: str | Path, image: np.ndarray) -> None:
    """Write ``image`` as a PNG file, atomically."""
    try:
        data = png_bytes(image)
    except (ValueError, cv2.error):
        raise InputError(f"{path}: could not encode the PNG") from None
    write_bytes_atomic(path, data)
