"""How the synthetic walls look: paint, wallpaper and tiles with known reflectance and texture.

With ``synth.paint_walls`` every wall face of a home gets a finish, drawn from
its own random stream (``np.random.default_rng([scene seed, PAINT_STREAM])``),
so no other random draw of the generator or the writers changes: the home's
geometry, labels and scan noise are the same with and without paint.

Finishes (:data:`FINISH_WEIGHTS`):

* ``plain``: light paint, one colour, relative luminance 0.8-1.0, no texture;
* ``dark``: dark paint, relative luminance about 0.04-0.13;
* ``colour``: a strong colour (red, blue, green, ochre), saturated, its luminance that of the colour;
* ``wallpaper``: vertical stripes 0.2 m wide of a light and a darker shade (texture 0.2-0.35);
* ``tiles``: a 0.2 m checker of two shades from the floor to 1.2-1.6 m, plain light paint above.

Each finish is a function of the face coordinates ``(u along p0 -> p1, z)``; the
scan writers colour every point of the face's wall instance with it.  Its known
appearance goes into the ground truth (:func:`suitable_mask`): a region is
suitable where its relative luminance is at least :data:`LUMINANCE_FLOOR` and
its pattern contrast at most :data:`TEXTURE_CEILING` (the defaults of
``score.luminance_floor`` and ``score.texture_ceiling``, see
:mod:`projscore.appearance`).  Relative luminance is measured against
:data:`WHITE`, the light paint the brightest walls have.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..appearance import luminance
from .scene import SceneDescription, WallFace

PAINT_STREAM = 0x5041494E
"""Second word of the paint's random stream (``[scene seed, PAINT_STREAM]``)."""
FINISH_WEIGHTS: dict[str, float] = {
    "plain": 0.55,
    "dark": 0.1,
    "colour": 0.12,
    "wallpaper": 0.13,
    "tiles": 0.1,
}
"""Probability of each finish per wall face."""
WHITE = (240, 238, 232)
"""The reference light paint (relative luminance 1)."""
LUMINANCE_FLOOR = 0.35
TEXTURE_CEILING = 0.12
STRIPE_M = 0.2
"""Width of a wallpaper stripe and of a tile, metres."""
_STRONG = ((190, 40, 35), (35, 70, 160), (40, 120, 60), (200, 140, 30))


@dataclass(frozen=True)
class Finish:
    """The finish of one wall face."""

    kind: str
    base: tuple[int, int, int]
    """Main colour (sRGB 0-255)."""
    second: tuple[int, int, int]
    """Second shade of a pattern (wallpaper stripes, tiles); the base colour for plain finishes."""
    pattern_top_m: float = 0.0
    """Tiles: height above the floor of the tiled band's top (plain ``WHITE``-like paint above), metres."""

    def colours(self, u: np.ndarray, z: np.ndarray) -> np.ndarray:
        """(n, 3) uint8 colour at face coordinates ``u`` (along the face) and ``z`` (above the floor), metres."""
        base = np.array(self.base, dtype=np.uint8)
        out = np.broadcast_to(base, (u.size, 3)).copy()
        if self.kind == "wallpaper":
            out[np.floor(u / STRIPE_M).astype(np.int64) % 2 == 1] = self.second
        elif self.kind == "tiles":
            tiled = z < self.pattern_top_m
            odd = (np.floor(u / STRIPE_M).astype(np.int64) + np.floor(z / STRIPE_M).astype(np.int64)) % 2 == 1
            out[tiled & odd] = self.second
            out[~tiled] = WHITE
        return out

    def relative_luminance(self) -> tuple[float, float]:
        """Relative luminance of the two shades (against :data:`WHITE`)."""
        ref = float(luminance(np.array(WHITE)))
        return float(luminance(np.array(self.base))) / ref, float(luminance(np.array(self.second))) / ref

    def texture(self) -> float:
        """Pattern contrast: standard deviation of the relative luminance over the pattern (0 for plain)."""
        if self.kind not in ("wallpaper", "tiles"):
            return 0.0
        a, b = self.relative_luminance()
        return abs(a - b) / 2.0  # two shades in equal shares

    def summary(self) -> dict:
        """The ground truth's record of the finish."""
        a, b = self.relative_luminance()
        return {
            "kind": self.kind, "base_rgb": list(self.base), "second_rgb": list(self.second),
            "relative_luminance": round(min(a, b) if self.kind == "wallpaper" else a, 4),
            "texture": round(self.texture(), 4), "pattern_top_m": self.pattern_top_m,
        }  # fmt: skip


def _shade(rng: np.random.Generator, lo: float, hi: float, tint: tuple[int, int, int] = WHITE) -> tuple:
    f = rng.uniform(lo, hi)
    return tuple(int(round(c * f)) for c in tint)


def draw_finish(rng: np.random.Generator) -> Finish:
    """One face's finish (:data:`FINISH_WEIGHTS`)."""
    kinds = list(FINISH_WEIGHTS)
    p = np.array([FINISH_WEIGHTS[k] for k in kinds])
    kind = kinds[int(rng.choice(len(kinds), p=p / p.sum()))]
    if kind == "plain":
        c = _shade(rng, 0.93, 1.0)
        return Finish(kind, c, c)
    if kind == "dark":
        c = _shade(rng, 0.45, 0.8, (120, 110, 100))
        return Finish(kind, c, c)
    if kind == "colour":
        c = _STRONG[int(rng.integers(len(_STRONG)))]
        return Finish(kind, c, c)
    light = _shade(rng, 0.93, 1.0)
    if kind == "wallpaper":
        return Finish(kind, light, _shade(rng, 0.55, 0.65, (230, 215, 190)))
    return Finish(
        kind, light, _shade(rng, 0.5, 0.6, (200, 220, 230)), float(np.round(rng.uniform(1.2, 1.6), 2))
    )


def scene_finishes(scene: SceneDescription) -> dict[int, Finish]:
    """Face id -> finish, from the scene's own paint stream."""
    rng = np.random.default_rng([int(scene.seed), PAINT_STREAM])
    return {face.id: draw_finish(rng) for face in scene.faces}


def paint_points(
    scene: SceneDescription,
    finishes: dict[int, Finish],
    xyz: np.ndarray,
    instance: np.ndarray,
    rgb: np.ndarray,
) -> np.ndarray:
    """``rgb`` with every point of a wall face's instance coloured by its face's finish at its position."""
    out = np.array(rgb, dtype=np.uint8, copy=True)
    for face in scene.faces:
        sel = np.flatnonzero(instance == face.instance)
        if sel.size == 0:
            continue
        u = (xyz[sel, :2] - np.asarray(face.p0, dtype=np.float64)) @ face.direction
        out[sel] = finishes[face.id].colours(u, xyz[sel, 2] - face.z_min_m)
    return out


def suitable_mask(face: WallFace, finish: Finish, shape: tuple[int, int], resolution_m: float) -> np.ndarray:
    """(n_v, n_u) bool on the ground truth's face grid: the finish is suitable there (module doc)."""
    n_v, n_u = shape
    z = (np.arange(n_v) + 0.5) * resolution_m  # row centres above the face's bottom, as in paint_points
    a, b = finish.relative_luminance()
    if finish.kind in ("plain", "dark", "colour"):
        return np.full(shape, a >= LUMINANCE_FLOOR)
    if finish.kind == "wallpaper":
        return np.full(shape, min(a, b) >= LUMINANCE_FLOOR and finish.texture() <= TEXTURE_CEILING)
    ok_tiles = min(a, b) >= LUMINANCE_FLOOR and finish.texture() <= TEXTURE_CEILING
    row_ok = np.where(z < finish.pattern_top_m, ok_tiles, True)
    return np.repeat(row_ok[:, None], n_u, axis=1)
