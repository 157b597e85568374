"""Wall segment extraction: Algorithm 1 of the paper (iterative RANSAC, thin/thick sets, longest run).

Walls are vertical planes, so a wall is a line in the floor plane.  Each round:

1. RANSAC a line through the floor-plane projections (x, y) of the NDT means of
   the remaining surface-class cells with threshold ``alpha``; every remaining
   cell within ``alpha`` of it is a *thick* inlier (C_thick: the wall's body,
   an occluder for the other walls).
2. RANSAC again inside the thick set with threshold ``0.5 * voxel_size`` and
   refine that line by total least squares on its inliers (twice).  The thick
   set is then re-collected within ``alpha`` of the refined line (the first
   hypothesis can be off by up to ``alpha``; a thick set centred on the wall
   does not eat into the neighbouring walls), and its cells within
   ``0.5 * voxel_size`` of the line are the *thin* inliers (C_thin: the wall
   surface an image may be projected on).
3. Cut the line where a column of thin cells is lower than
   ``min_wall_height_gap_m`` (doors, the gap between two collinear walls) and
   keep the longest run; thin and thick sets are cut to its extent.
4. Stop when the thin set has fewer than ``min_wall_size_cells`` cells;
   otherwise record the wall, remove its thick cells and go on.

Two switches of :class:`~projscore.config.WallsConfig` turn parts off for the
ablations: ``semantics=False`` takes every cell but floor and ceiling as a
candidate (step 1 on all vertical structure), ``thin_refit=False`` skips step 2
(the thin set is the thick set, the line the first RANSAC line).

RANSAC is a small vectorised 2D line RANSAC written here rather than Open3D's
``segment_plane``: the model is vertical by construction (two samples per
hypothesis instead of three, no hypotheses to reject for not being vertical),
all hypotheses are scored at once with one matrix product, and the random
choices come from one ``np.random.default_rng(seed)`` so the result is the
same bytes for the same seed (Open3D's RANSAC is multi-threaded with a global
seed).  Hypotheses are scored on a fixed random subset of at most
``_EVAL_CAP`` cells (the winner's inliers are then counted on all cells),
which keeps a 90 m^2 home well under a second.

Conventions of the result:

* ``normal`` points into the room: to the side of the segment with more floor
  cells within ``_NORMAL_BAND_M`` (ties: towards the floor centroid).
* ``p0 -> p1`` runs so that ``normal`` is on its left (counter-clockwise
  around a room seen from above).
* Gap detection works on ``voxel_size / 2`` bins along the line.  A bin's
  column is the set of thin cells whose footprint, projected on the line,
  covers it (the footprint, not the mean, so diagonal walls show no spurious
  gaps between cell means); its height is the span from its lowest to its
  highest cell.  The span rather than the number of cells, because real scans
  are sparse: on the ScanNet scans of ``../shared/realdata`` counting cells
  found 7 of 21 wall instances in 27 pieces, the span 10 of 21 in 21.
* ``other_ijk`` (B_other) are the occupied cells in no wall's thick set,
  *except* floor-labelled cells at floor height (mean within one voxel of
  ``floor_z``) and ceiling-labelled cells.  Those bound the room: a segment
  from the projector inside the room to a wall point cannot pass through the
  floor or ceiling planes, and their voxel boxes (which stick up to one voxel
  into the room) would only hide the lowest and highest wall row through
  quantisation.  Other cells that touch the floor (furniture) stay in.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .config import WallsConfig
from .errors import SceneError
from .ndt import covariance_matrix
from .types import (
    FURNITURE_CLASSES,
    NYU40_CEILING,
    NYU40_FLOOR,
    SURFACE_CLASS_LABELS,
    VoxelMap,
    Wall,
    WallSet,
)

_EVAL_CAP = 2048
"""At most this many cells score the RANSAC hypotheses."""
_HYPOTHESIS_CHUNK = 256
"""Hypotheses scored per matrix product (bounds memory at cap x chunk)."""
_NORMAL_BAND_M = 1.0
"""Floor cells up to this far from a wall decide which side is the room."""


def ransac_line(
    xy: np.ndarray, thresh_m: float, n_iter: int, min_sep_m: float, rng: np.random.Generator
) -> tuple[np.ndarray, float] | None:
    """Best line ``n . p = c`` (unit ``n``) through most of ``xy`` within ``thresh_m``; None if degenerate."""
    n = xy.shape[0]
    if n < 2:
        return None
    i = rng.integers(0, n, size=n_iter)
    j = rng.integers(0, n, size=n_iter)
    d = xy[j] - xy[i]
    length = np.hypot(d[:, 0], d[:, 1])
    ok = length >= min_sep_m
    if not ok.any():
        ok = length > 1e-9
        if not ok.any():
            return None
    d, length, i = d[ok], length[ok], i[ok]
    normals = np.stack([-d[:, 1], d[:, 0]], 1) / length[:, None]
    offsets = np.einsum("ij,ij->i", normals, xy[i])
    if n > _EVAL_CAP:
        sub = xy[np.sort(rng.choice(n, size=_EVAL_CAP, replace=False))]
    else:
        sub = xy
    scores = np.empty(normals.shape[0], dtype=np.int64)
    for s in range(0, normals.shape[0], _HYPOTHESIS_CHUNK):
        dist = np.abs(sub @ normals[s : s + _HYPOTHESIS_CHUNK].T - offsets[s : s + _HYPOTHESIS_CHUNK])
        scores[s : s + _HYPOTHESIS_CHUNK] = np.count_nonzero(dist < thresh_m, axis=0)
    best = int(np.argmax(scores))
    return normals[best], float(offsets[best])


def fit_line_lsq(xy: np.ndarray) -> tuple[np.ndarray, float]:
    """Total least-squares line through ``xy`` (at least 2 distinct points): unit normal and offset."""
    centroid = xy.mean(axis=0)
    cov = np.cov((xy - centroid).T, bias=True)
    _, vecs = np.linalg.eigh(cov)
    normal = vecs[:, 0]  # smallest eigenvalue: across the line
    return normal, float(normal @ centroid)


def _longest_run(
    u_center: np.ndarray, k: np.ndarray, voxel: float, direction: np.ndarray, min_height_m: float
) -> tuple[float, float] | None:
    """u-range of the longest stretch of the line whose thin columns are at least ``min_height_m`` tall."""
    half = 0.5 * voxel * (abs(direction[0]) + abs(direction[1]))  # projected half footprint of a cell
    bin_w = 0.5 * voxel
    u0 = float(u_center.min()) - half
    eps = 0.02  # in bins: cell centres projected on a slightly tilted line are off the lattice by ~1e-6
    n_bins = int(np.ceil((float(u_center.max()) + half - u0) / bin_w - eps)) + 1
    k_rel = (k - k.min()).astype(np.int64)
    covered = np.zeros((n_bins, int(k_rel.max()) + 1), dtype=bool)
    first = np.floor((u_center - half - u0) / bin_w + eps).astype(np.int64)
    last = np.floor((u_center + half - u0) / bin_w - eps).astype(np.int64)
    for off in range(int((last - first).max()) + 1):
        sel = first + off <= last
        covered[np.clip(first[sel] + off, 0, n_bins - 1), k_rel[sel]] = True
    # Column height = span from its lowest to its highest thin cell: holes inside a column (a picture, a
    # sparsely scanned patch) do not make it a gap; only a column whose wall is short overall does.
    any_level = covered.any(axis=1)
    top = covered.shape[1] - np.argmax(covered[:, ::-1], axis=1)
    height_m = np.where(any_level, top - np.argmax(covered, axis=1), 0) * voxel
    tall = height_m >= min_height_m - 1e-9
    if not tall.any():
        return None
    # Runs of consecutive tall bins: the longest wins, the first on ties.
    edges = np.diff(np.concatenate([[0], tall.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    best = int(np.argmax(stops - starts))
    return u0 + starts[best] * bin_w, u0 + stops[best] * bin_w


def orient(
    normal: np.ndarray, offset: float, u_lo: float, u_hi: float, floor_xy: np.ndarray, fallback_xy: np.ndarray
) -> float:
    """+1 if ``normal`` points into the room, else -1 (see the module doc)."""
    direction = np.array([normal[1], -normal[0]])
    if floor_xy.shape[0]:
        s = floor_xy @ normal - offset
        u = floor_xy @ direction
        near = (u >= u_lo) & (u <= u_hi) & (np.abs(s) <= _NORMAL_BAND_M)
        pos = int(np.count_nonzero(near & (s > 0)))
        neg = int(np.count_nonzero(near & (s < 0)))
        if pos != neg:
            return 1.0 if pos > neg else -1.0
    side = float(fallback_xy @ normal - offset)
    return 1.0 if side >= 0 else -1.0


def sorted_ijk(ijk: np.ndarray) -> np.ndarray:
    """(n, 3) int32 cells in lexicographic (i, j, k) order (the order every WallSet stores)."""
    ijk = np.asarray(ijk, dtype=np.int32).reshape(-1, 3)
    return ijk[np.lexsort((ijk[:, 2], ijk[:, 1], ijk[:, 0]))]


def other_cells(vmap: VoxelMap, in_thick: np.ndarray) -> np.ndarray:
    """B_other: sorted ijk of the cells in no thick set (``in_thick`` (M,) bool), less the room's floor
    at floor height and its ceiling (see the module doc)."""
    boundary = vmap.semantic == NYU40_CEILING
    if np.isfinite(vmap.floor_z):
        floor = vmap.semantic == NYU40_FLOOR
        boundary |= floor & (np.abs(vmap.mean[:, 2] - vmap.floor_z) <= float(vmap.voxel_size))
    return sorted_ijk(vmap.ijk[~in_thick & ~boundary])


def _vertical_cells(vmap: VoxelMap, idx: np.ndarray) -> np.ndarray:
    """The cells of ``idx`` whose points lie on a vertical face: the NDT normal (the covariance's
    smallest eigenvector) at least 45 degrees from vertical; cells of fewer than 3 points are kept."""
    if idx.size == 0:
        return idx
    cov = covariance_matrix(vmap.cov[idx].astype(np.float64))
    _, vecs = np.linalg.eigh(cov)
    normal_z = np.abs(vecs[:, 2, 0])
    keep = (normal_z < np.sqrt(0.5)) | (vmap.count[idx] < 3)
    return idx[keep]


def _class_cells(vmap: VoxelMap, cfg: WallsConfig, surface_class: str) -> np.ndarray:
    """Indices of the candidate cells of one surface kind (``wall``: as configured, see the module doc)."""
    if surface_class == "wall":
        if cfg.semantics:
            return np.flatnonzero(np.isin(vmap.semantic, np.asarray(cfg.surface_labels)))
        # every vertical planar structure is a candidate: all cells but the floor and the ceiling
        return np.flatnonzero(~np.isin(vmap.semantic, np.array([NYU40_FLOOR, NYU40_CEILING])))
    idx = np.flatnonzero(np.isin(vmap.semantic, np.asarray(SURFACE_CLASS_LABELS[surface_class])))
    # A furniture box's top is labelled like its front; only its vertical faces are surfaces.
    return _vertical_cells(vmap, idx) if surface_class in FURNITURE_CLASSES else idx


def _cell_colours(vmap: VoxelMap, ijk: np.ndarray) -> np.ndarray:
    """(n, 3) float32 ``rgb_mean`` of the map cells ``ijk`` (each one of the map's cells)."""
    keys = _pack_ijk(vmap.ijk)
    pos = np.searchsorted(keys, _pack_ijk(ijk))
    return np.asarray(vmap.rgb_mean, dtype=np.float32)[pos]


def _pack_ijk(ijk: np.ndarray) -> np.ndarray:
    shifted = np.asarray(ijk, dtype=np.int64).reshape(-1, 3) + (1 << 20)
    return (shifted[:, 0] << 42) | (shifted[:, 1] << 21) | shifted[:, 2]


def extract_walls(vmap: VoxelMap, cfg: WallsConfig, alpha_m: float, seed: int) -> WallSet:
    """Algorithm 1: the wall segments of ``vmap`` and the other occluding cells (B_other).

    ``alpha_m`` is the thick-inlier threshold (``cfg.alpha_for(profile)``); ``seed``
    seeds every random choice.  Raises :class:`SceneError` if the map has no
    surface-class cell.  A map whose surface cells form no wall of
    ``cfg.min_wall_size_cells`` gives an empty ``walls`` tuple.
    """
    if alpha_m <= 0:
        raise SceneError(f"scene {vmap.scene_id}: wall RANSAC threshold alpha must be > 0, got {alpha_m}")
    voxel = float(vmap.voxel_size)
    surface = _class_cells(vmap, cfg, "wall")
    if surface.size == 0:
        names = ", ".join(str(v) for v in cfg.surface_labels)
        raise SceneError(f"scene {vmap.scene_id}: no cells labelled as a wall surface (NYU40 ids {names})")
    rng = np.random.default_rng(seed)
    xy_all = vmap.mean[:, :2].astype(np.float64)
    floor_sel = vmap.semantic == NYU40_FLOOR
    floor_xy = xy_all[floor_sel]
    fallback_xy = floor_xy.mean(axis=0) if floor_xy.shape[0] else xy_all.mean(axis=0)

    in_thick = np.zeros(len(vmap), dtype=bool)
    walls: list[Wall] = []
    # Walls first (the paper's walls, with the paper's random draws), then the other kinds in config order.
    for surface_class in ("wall", *(c for c in cfg.surface_classes if c != "wall")):
        cells = surface if surface_class == "wall" else _class_cells(vmap, cfg, surface_class)
        cells = cells[~in_thick[cells]]
        _segments(vmap, cfg, surface_class, cells, alpha_m, rng, in_thick, walls, floor_xy, fallback_xy)
    if cfg.store_colours and vmap.rgb_mean is not None:
        walls = [dataclasses.replace(w, thin_rgb=_cell_colours(vmap, w.thin_ijk)) for w in walls]

    return WallSet(
        walls=tuple(walls),
        other_ijk=other_cells(vmap, in_thick),
        voxel_size=voxel,
        origin=np.asarray(vmap.origin, dtype=np.float64).copy(),
        floor_z=float(vmap.floor_z),
    )


def _segments(
    vmap: VoxelMap,
    cfg: WallsConfig,
    surface_class: str,
    remaining: np.ndarray,
    alpha_m: float,
    rng: np.random.Generator,
    in_thick: np.ndarray,
    walls: list[Wall],
    floor_xy: np.ndarray,
    fallback_xy: np.ndarray,
) -> None:
    """Algorithm 1's rounds on the candidate cells ``remaining`` of one surface kind: appends the segments
    to ``walls`` and marks their thick cells in ``in_thick``."""
    voxel = float(vmap.voxel_size)
    thin_thresh = 0.5 * voxel
    min_sep = 2.0 * voxel
    min_cells = cfg.min_cells_for(surface_class, voxel)
    xy_all = vmap.mean[:, :2].astype(np.float64)
    center_xy_all = vmap.centers()[:, :2]
    while len(walls) < cfg.max_walls and remaining.size >= 2:
        xy = xy_all[remaining]
        model = ransac_line(xy, alpha_m, cfg.ransac_iterations, min_sep, rng)
        if model is None:
            break
        normal, offset = model
        thick = remaining[np.abs(xy @ normal - offset) < alpha_m]
        thick_xy = xy_all[thick]
        if cfg.thin_refit:
            model = ransac_line(thick_xy, thin_thresh, cfg.ransac_iterations, min_sep, rng)
            if model is None:
                break
            normal, offset = model
            thin_mask = np.abs(thick_xy @ normal - offset) < thin_thresh
            for _ in range(2):  # least-squares refinement, then re-collect the thin inliers
                if np.count_nonzero(thin_mask) < 2:
                    break
                normal, offset = fit_line_lsq(thick_xy[thin_mask])
                thin_mask = np.abs(thick_xy @ normal - offset) < thin_thresh
            # Re-collect the thick set around the refined line: the RANSAC hypothesis that found the wall
            # can be off by up to alpha, which would make the occluder lopsided and eat into neighbours.
            thick = remaining[np.abs(xy @ normal - offset) < alpha_m]
            thick_xy = xy_all[thick]
            thin = thick[np.abs(thick_xy @ normal - offset) < thin_thresh]
        else:  # no B_thin refit: the thick RANSAC line is the wall and its whole thick set the surface
            thin = thick
        if thin.size < min_cells:
            break
        direction = np.array([normal[1], -normal[0]])
        u_thin = center_xy_all[thin] @ direction
        run = _longest_run(u_thin, vmap.ijk[thin, 2], voxel, direction, cfg.min_wall_height_gap_m)
        if run is None:
            break
        u_lo, u_hi = run
        in_run = (u_thin >= u_lo) & (u_thin <= u_hi)
        thin, u_thin = thin[in_run], u_thin[in_run]
        if thin.size < min_cells:
            break
        # The segment spans the projected footprints of its thin cells (exact, unlike the bin edges).
        half = 0.5 * voxel * (abs(direction[0]) + abs(direction[1]))
        u_lo, u_hi = float(u_thin.min()) - half, float(u_thin.max()) + half
        u_thick = center_xy_all[thick] @ direction
        thick = thick[(u_thick >= u_lo) & (u_thick <= u_hi)]
        sign = orient(normal, offset, u_lo, u_hi, floor_xy, fallback_xy)
        if sign < 0:  # flip the line so that the normal points into the room, p0 -> p1 stays left-handed
            normal, offset, u_lo, u_hi = -normal, -offset, -u_hi, -u_lo
            direction = -direction
        foot = offset * normal
        dist = xy_all[thin] @ normal - offset
        k_thin = vmap.ijk[thin, 2].astype(np.float64)
        z0 = float(vmap.origin[2])
        walls.append(
            Wall(
                p0=foot + u_lo * direction,
                p1=foot + u_hi * direction,
                normal=normal.copy(),
                z_min=z0 + float(k_thin.min()) * voxel,
                z_max=z0 + (float(k_thin.max()) + 1.0) * voxel,
                thin_ijk=sorted_ijk(vmap.ijk[thin]),
                thick_ijk=sorted_ijk(vmap.ijk[thick]),
                rms_m=float(np.sqrt(np.mean(dist * dist))),
                inliers=int(thin.size),
                surface_class=surface_class,
            )
        )
        in_thick[thick] = True
        remaining = remaining[~in_thick[remaining]]
