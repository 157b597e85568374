"""Colours of the 3D scene: NYU40 classes, the score heat map and the floor layers (RGB(A) uint8)."""

from __future__ import annotations

import cv2
import numpy as np

from ..types import FREE, OCCUPIED, UNKNOWN

# A fixed palette for the NYU40 ids (index = id); walls, floor and ceiling in quiet tones so that
# furniture stands out.  Ids without a colour of their own share a hue from the golden-angle walk.
_NAMED = {
    0: (160, 160, 160),
    1: (205, 198, 180),
    2: (120, 110, 100),
    8: (214, 39, 40),
    9: (31, 119, 180),
    11: (255, 127, 14),
    22: (230, 230, 240),
    25: (148, 103, 189),
    30: (44, 160, 44),
}


def _palette() -> np.ndarray:
    out = np.zeros((256, 3), np.uint8)
    for i in range(256):
        hue = int((i * 137.508) % 180)
        hsv = np.array([[[hue, 150, 210]]], np.uint8)
        out[i] = cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)[0, 0]
    for i, rgb in _NAMED.items():
        out[i] = rgb
    return out


NYU40_PALETTE = _palette()
"""(256, 3) uint8 RGB colour of every NYU40 id."""

TRUE_POSITIVE_RGB = (40, 200, 60)
FALSE_POSITIVE_RGB = (230, 40, 40)
FREE_REGION_RGBA = (60, 220, 90, 110)


def semantic_rgb(semantic: np.ndarray) -> np.ndarray:
    """(N, 3) uint8 colours of (N,) NYU40 ids."""
    return NYU40_PALETTE[np.clip(np.asarray(semantic, dtype=np.int64), 0, 255)]


def heat_rgba(score: np.ndarray, vmax: float) -> np.ndarray:
    """(H, W, 4) uint8 viridis colours of (H, W) scores in [0, vmax]; transparent where the score is 0."""
    score = np.asarray(score, dtype=np.float64)
    scale = 255.0 / vmax if vmax > 0 else 0.0
    level = np.clip(np.rint(score * scale), 0, 255).astype(np.uint8)
    bgr = cv2.applyColorMap(level, cv2.COLORMAP_VIRIDIS)
    rgba = np.dstack([bgr[..., ::-1], np.where(score > 0, 255, 0).astype(np.uint8)])
    return rgba


def floor_rgba(occupancy: np.ndarray, reachable: np.ndarray) -> np.ndarray:
    """(H, W, 4) uint8: occupied dark, free light grey, reachable light blue, unknown transparent."""
    out = np.zeros((*occupancy.shape, 4), np.uint8)
    out[occupancy == FREE] = (215, 215, 215, 255)
    out[occupancy == OCCUPIED] = (70, 70, 70, 255)
    out[(occupancy == FREE) & reachable] = (170, 200, 235, 255)
    out[occupancy == UNKNOWN] = (0, 0, 0, 0)
    return out
