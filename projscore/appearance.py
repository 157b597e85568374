"""How a surface looks: per wall cell luminance, texture and colour, and the suitability they give.

The paper scores a surface by its geometry alone; a projected image is only as
good as the surface under it.  This module turns the mean colour of each wall
cell (``rgb_mean`` of the NDT map, kept per thin cell in ``Wall.thin_rgb`` with
``walls.store_colours``) into a suitability in [0, 1] and a usable mask, which
:class:`projscore.score.PoseScorer` applies with ``score.appearance``.

Physical reading
----------------
A projector of ``N`` lumens lighting an image of area ``A`` m^2 puts an
illuminance ``E = N / A`` lux on it.  A matte (Lambertian) surface of
reflectance ``r`` sends back a luminance ``L = r E / pi`` cd/m^2.  Ambient light
``E_a`` adds ``r E_a / pi`` to the image's black and white alike, so the image's
contrast ``1 + E / E_a`` does not depend on ``r``, but its brightness does:
a viewer in a lit room needs ``L >= L_min`` (about 30-50 cd/m^2), that is

    r >= r_min = pi * A * L_min / N.

Scans are not radiometrically calibrated, so the reflectance is measured
against the scene's brightest wall colour (a high percentile of the wall
cells' luminance, :data:`REFERENCE_PERCENTILE`), taken as white paint of
reflectance ``r_ref`` (about 0.8-0.85): the *relative luminance* of a cell is
``l = Y / Y_ref ~ r / r_ref``, and ``score.luminance_floor = r_min / r_ref``.
The default 0.35 is, for example, ``N = 300`` lm, ``A = 0.6`` m^2 (a 1.17 m
diagonal), ``L_min = 45`` cd/m^2 and ``r_ref = 0.85``; a brighter projector or a
smaller image lowers it, brighter ambient light (a higher ``L_min``) raises it.

A pattern on the surface (wallpaper, tiles, grain) multiplies the image by its
own reflectance variation: a pattern of Weber contrast ``c`` is seen through
the image at contrast ``c``.  The *texture* of a cell is the standard deviation
of the relative luminance over the cell and its 8 neighbours on the wall grid
(0 for a plain surface); ``score.texture_ceiling`` (default 0.12) is the pattern
contrast above which text and fine detail of the image are no longer readable.
Patterns finer than a cell average out in the map's mean colours; only their
mean darkening is seen.

A strongly coloured surface reflects the three primaries unevenly and tints
the image.  Its *saturation* ``1 - min / max`` of the linear channel values
(0 for grey) lowers the suitability by ``score.colour_weight`` times itself.

Suitability of a cell:

    s = l * (1 - colour_weight * saturation) * max(0, 1 - texture / texture_ceiling),

and a cell can hold the image only when ``l >= luminance_floor`` and
``texture <= texture_ceiling``.  The score of an image is scaled by the mean
``s`` of the cells under it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.ndimage import convolve

REFERENCE_PERCENTILE = 90.0
"""The scene's brightest wall colour: this percentile of the wall cells' luminance (the brightest tenth of
the walls; a higher one follows glare, lamps and sunlit patches of an uncalibrated scan)."""


class Appearance(NamedTuple):
    """Per-cell appearance of one wall grid, each (nv, nu) float64 (NaN where the grid has no cell)."""

    luminance: np.ndarray
    """Relative luminance ``Y / Y_ref`` in [0, 1]."""
    texture: np.ndarray
    """Standard deviation of the relative luminance over the cell and its neighbours."""
    saturation: np.ndarray
    """``1 - min / max`` of the linear channels, in [0, 1]."""
    suitability: np.ndarray
    """``s`` of the module doc, in [0, 1]."""
    usable: np.ndarray
    """(nv, nu) bool: luminance at least the floor and texture at most the ceiling."""


def srgb_to_linear(rgb: np.ndarray) -> np.ndarray:
    """(..., 3) sRGB values 0-255 -> linear values in [0, 1] (the sRGB transfer function)."""
    c = np.clip(np.asarray(rgb, dtype=np.float64) / 255.0, 0.0, 1.0)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def luminance(rgb: np.ndarray) -> np.ndarray:
    """(...,) linear luminance Y in [0, 1] of sRGB colours (..., 3) 0-255 (Rec. 709 weights)."""
    lin = srgb_to_linear(rgb)
    return lin @ np.array([0.2126, 0.7152, 0.0722])


def saturation(rgb: np.ndarray) -> np.ndarray:
    """(...,) ``1 - min / max`` of the linear channels (0 for grey and black)."""
    lin = srgb_to_linear(rgb)
    hi = lin.max(axis=-1)
    lo = lin.min(axis=-1)
    return np.where(hi > 0, 1.0 - lo / np.maximum(hi, 1e-12), 0.0)


def reference_luminance(colour_grids: list[np.ndarray]) -> float:
    """``Y_ref``: :data:`REFERENCE_PERCENTILE` of the luminance of every cell of every wall (NaN: none)."""
    ys = [luminance(g[np.isfinite(g[..., 0])]) for g in colour_grids]
    ys = [y for y in ys if y.size]
    if not ys:
        return float("nan")
    return float(np.percentile(np.concatenate(ys), REFERENCE_PERCENTILE))


def local_texture(values: np.ndarray) -> np.ndarray:
    """(nv, nu) standard deviation of ``values`` over each cell and its 8 neighbours (NaN = no cell)."""
    present = np.isfinite(values)
    v = np.where(present, values, 0.0)
    kernel = np.ones((3, 3))
    n = convolve(present.astype(np.float64), kernel, mode="constant")
    s1 = convolve(v, kernel, mode="constant")
    s2 = convolve(v * v, kernel, mode="constant")
    mean = s1 / np.maximum(n, 1.0)
    var = np.maximum(s2 / np.maximum(n, 1.0) - mean * mean, 0.0)
    return np.where(present, np.sqrt(var), np.nan)


def wall_appearance(
    colours: np.ndarray, y_ref: float, luminance_floor: float, texture_ceiling: float, colour_weight: float
) -> Appearance:
    """The :class:`Appearance` of one wall grid of colours ``(nv, nu, 3)`` (0-255, NaN = no cell)."""
    present = np.isfinite(colours[..., 0])
    filled = np.where(present[..., None], colours, 0.0)
    y = luminance(filled)
    rel = np.clip(y / y_ref, 0.0, 1.0) if y_ref > 0 else np.ones_like(y)
    rel = np.where(present, rel, np.nan)
    texture = local_texture(rel)
    sat = np.where(present, saturation(filled), np.nan)
    with np.errstate(invalid="ignore"):
        suit = rel * (1.0 - colour_weight * sat) * np.maximum(0.0, 1.0 - texture / texture_ceiling)
        usable = present & (rel >= luminance_floor) & (texture <= texture_ceiling)
    return Appearance(rel, texture, sat, np.where(present, suit, np.nan), usable)


def scene_appearance(
    colour_grids: list[np.ndarray], luminance_floor: float, texture_ceiling: float, colour_weight: float
) -> list[Appearance]:
    """The :class:`Appearance` of every wall grid of one scene (one reference luminance for all)."""
    y_ref = reference_luminance(colour_grids)
    return [wall_appearance(g, y_ref, luminance_floor, texture_ceiling, colour_weight) for g in colour_grids]
