"""Raster images (the projector's input image and the warped output) through OpenCV.

Figures drawn with matplotlib are saved by :mod:`projscore.report`; these are
the pixel arrays a command reads and writes as they are.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import PIL.Image

from ..errors import InputError
from . import write_bytes_atomic

MAX_IMAGE_PIXELS = 40_000_000
"""Largest content image read, in pixels (an 8K frame is 33 MP); larger ones are refused before decoding."""


def image_size(path: Path) -> tuple[int, int] | None:
    """(width, height) from the file's header alone (Pillow decodes no pixel here); None if unknown."""
    # Pillow's own bomb check refuses very large images without telling their size; this bound is ours.
    limit, PIL.Image.MAX_IMAGE_PIXELS = PIL.Image.MAX_IMAGE_PIXELS, None
    try:
        with PIL.Image.open(path) as img:
            return int(img.width), int(img.height)
    except (OSError, ValueError):
        return None
    finally:
        PIL.Image.MAX_IMAGE_PIXELS = limit


def read_image(path: str | Path, max_pixels: int = MAX_IMAGE_PIXELS) -> np.ndarray:
    """(H, W, 3) uint8 BGR pixels of an image file (PNG, JPEG ...), at most ``max_pixels`` of them."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: file not found")
    size = image_size(path)
    if size is not None and size[0] * size[1] > max_pixels:
        raise InputError(
            f"{path}: image of {size[0]} x {size[1]} pixels is larger than the {max_pixels / 1e6:.0f} MP "
            "this command reads; scale it down first"
        )
    try:
        img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    except cv2.error:
        img = None
    if img is None:
        raise InputError(f"{path}: not a readable image")
    if img.shape[0] * img.shape[1] > max_pixels:  # a format whose header Pillow cannot read
        raise InputError(f"{path}: image of {img.shape[1]} x {img.shape[0]} pixels is larger than allowed")
    return img


def read_rgb(path: str | Path, max_pixels: int = MAX_IMAGE_PIXELS) -> np.ndarray:
    """(H, W, 3) uint8 RGB pixels of an image file (:func:`read_image` in RGB order)."""
    return np.ascontiguousarray(read_image(path, max_pixels)[..., ::-1])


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
