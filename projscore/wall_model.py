"""Whole walls: one segment per physical wall, from the map's wall instances, merged across explained gaps.

Each instance's wall cells are cut into vertical planes by their own NDT planes (no random draw), planes
facing the same way on one line merge into one wall across a gap unless floor passes through it, and a
wall's surface (thin) cells are those on its line or on their own piece's plane, less those behind
furniture against it or behind a fixture in it.  ``docs/wall_model.md`` has every step and its options
(config section ``whole_walls``).

What a reader must know: every step is local.  A wall depends only on its own groups' cells and the cells
beside it, and walls are ordered by their smallest cell, so a change of the map elsewhere changes no wall
and no wall id.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .config import WholeWallsConfig
from .errors import SceneError
from .ndt import covariance_matrix
from .types import NYU40_CEILING, NYU40_FLOOR, NYU40_WALL, VoxelMap, Wall, WallSet
from .walls import orient, other_cells, sorted_ijk

_OPENING_LABELS = (8, 9)
"""NYU40 door and window: such cells in a gap of a wall explain it."""


@dataclass(frozen=True)
class WallGap:
    """A gap along one wall between two of its pieces, bridged or kept (for ``walls.png``)."""

    wall: int
    """Index of the wall in the :class:`WallSet`."""
    a: tuple[float, float]
    """Floor-plane end of the piece before the gap, metres."""
    b: tuple[float, float]
    """Floor-plane start of the piece after it, metres."""
    bridged: bool
    reason: str
    """``door/window``, ``furniture`` or ``unscanned`` (bridged); ``passage`` or ``too long`` (kept)."""


@dataclass(frozen=True)
class WholeWalls:
    """The walls and how they were put together."""

    walls: WallSet
    pieces: tuple[tuple[tuple[float, float, float, float], ...], ...]
    """Per wall, its pieces as floor-plane segments (x0, y0, x1, y1), metres, in order along it."""
    gaps: tuple[WallGap, ...]


@dataclass
class _Piece:
    cells: np.ndarray  # indices into the map
    normal: np.ndarray  # unit, oriented into the room
    offset: float
    u_lo: float
    u_hi: float
    key: int  # smallest packed cell of the piece

    @property
    def direction(self) -> np.ndarray:
        return np.array([self.normal[1], -self.normal[0]])


@dataclass
class _Context:
    """What every step reads: the map, the options and arrays over the map's cells made once."""

    vmap: VoxelMap
    opts: WholeWallsConfig
    xy: np.ndarray
    """(M, 2) float64 cell means on the floor plane."""
    center_xy: np.ndarray
    """(M, 2) float64 cell centres on the floor plane."""
    normals: np.ndarray
    """(M, 2) :func:`_cell_normals` of the candidate cells (zero elsewhere)."""
    floor_xy: np.ndarray
    fallback_xy: np.ndarray
    opening_xy: np.ndarray
    other_xy: np.ndarray
    obstacle: np.ndarray
    """Indices of the obstacle cells (not wall, floor, ceiling or unlabelled)."""


def _packed(ijk: np.ndarray) -> np.ndarray:
    shifted = np.asarray(ijk, dtype=np.int64).reshape(-1, 3) + (1 << 20)
    return (shifted[:, 0] << 42) | (shifted[:, 1] << 21) | shifted[:, 2]


def _groups(vmap: VoxelMap, cand: np.ndarray) -> list[np.ndarray]:
    """The candidate cells by instance id; id 0 by 26-connected components (each sorted by index)."""
    inst = vmap.instance[cand]
    out = [cand[inst == i] for i in np.unique(inst[inst != 0])]
    loose = cand[inst == 0]
    if loose.size:
        pairs = cKDTree(vmap.ijk[loose].astype(np.float64)).query_pairs(1.75, output_type="ndarray")
        graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(loose.size,) * 2)
        _, label = connected_components(graph, directed=False)
        out += [loose[label == c] for c in np.unique(label)]
    return out


def _biased_cov(m: np.ndarray) -> np.ndarray:
    """``np.cov(m, bias=True)`` of rows of variables, by its own arithmetic (the same bits) without its
    argument handling, which costs more than the product itself on the few cells of one plane."""
    x = np.array(m, ndmin=2, dtype=np.float64)
    x -= x.mean(axis=1)[:, None]
    c = np.dot(x, x.T.conj())
    c *= np.true_divide(1, x.shape[1])
    return c.squeeze()


def _line_fit(xy: np.ndarray) -> tuple[np.ndarray, float]:
    """:func:`projscore.walls.fit_line_lsq` (the same bits): total least-squares line through ``xy``, unit
    normal and offset."""
    centroid = xy.mean(axis=0)
    _, vecs = np.linalg.eigh(_biased_cov((xy - centroid).T))
    normal = vecs[:, 0]
    return normal, float(normal @ centroid)


def _cell_normals(vmap: VoxelMap, cells: np.ndarray) -> np.ndarray:
    """(n, 2) unit floor-plane normals of the cells' NDT planes (smallest covariance axis); zero where a
    cell has fewer than 3 points or its plane is not near-vertical."""
    out = np.zeros((cells.size, 2))
    ok = vmap.count[cells] >= 3
    if not ok.any():
        return out
    _, vecs = np.linalg.eigh(covariance_matrix(vmap.cov[cells[ok]].astype(np.float64)))
    n = vecs[:, :, 0]
    horizontal = np.hypot(n[:, 0], n[:, 1])
    vertical = horizontal >= np.cos(np.radians(45.0))
    rows = np.flatnonzero(ok)[vertical]
    out[rows] = n[vertical, :2] / horizontal[vertical, None]
    return out


def _planes(ctx: _Context, cells: np.ndarray, thresh_m: float):
    """(normal, offset, cell indices) of the vertical planes of one group, largest first.

    Each hypothesis is the plane of one cell's NDT mean and normal (at most ``max_hypotheses`` cells, every
    k-th by cell key), so there is no random draw; a cell is an inlier when its mean lies within ``thresh_m``
    of the plane and its own normal (where it has one) is within ``normal_angle_deg`` of the plane's.
    """
    vmap, opts, xy_all = ctx.vmap, ctx.opts, ctx.xy
    cells = cells[np.argsort(_packed(vmap.ijk[cells]), kind="stable")]
    normals = ctx.normals[cells]
    has = np.hypot(normals[:, 0], normals[:, 1]) > 0
    cos_max = np.cos(np.radians(opts.normal_angle_deg))
    tight = 0.5 * thresh_m
    remaining = np.arange(cells.size)
    out = []
    while remaining.size >= opts.min_piece_cells:
        xy, nrm, hs = xy_all[cells[remaining]], normals[remaining], has[remaining]
        cand = np.flatnonzero(hs)
        if cand.size == 0:
            break
        cand = cand[:: max(1, cand.size // opts.max_hypotheses)]
        offsets = np.einsum("ij,ij->i", nrm[cand], xy[cand])
        dist = np.abs(xy @ nrm[cand].T - offsets)  # (n, h)
        agree = ~hs[:, None] | (np.abs(nrm @ nrm[cand].T) >= cos_max)
        score = np.count_nonzero((dist < tight) & agree, axis=0)
        best = int(np.argmax(score))
        normal, offset = nrm[cand[best]], float(offsets[best])
        fitted = None
        for _ in range(2):
            core = (np.abs(xy @ normal - offset) < tight) & (~hs | (np.abs(nrm @ normal) >= cos_max))
            if np.count_nonzero(core) < 2 or (fitted is not None and np.array_equal(core, fitted)):
                break  # the same cells refit to the same line
            normal, offset = _line_fit(xy[core])
            fitted = core
        inl = (np.abs(xy @ normal - offset) < thresh_m) & (~hs | (np.abs(nrm @ normal) >= cos_max))
        if np.count_nonzero(inl) < opts.min_piece_cells:
            break
        out.append((normal, offset, cells[remaining[inl]]))
        remaining = remaining[~inl]
    return out


def _split(u: np.ndarray, gap_m: float) -> list[np.ndarray]:
    order = np.argsort(u, kind="stable")
    cuts = np.flatnonzero(np.diff(u[order]) > gap_m) + 1
    return np.split(order, cuts)


def _extent(ctx: _Context, cells: np.ndarray, direction: np.ndarray) -> tuple[float, float]:
    half = 0.5 * float(ctx.vmap.voxel_size) * (abs(direction[0]) + abs(direction[1]))
    u = ctx.center_xy[cells] @ direction
    return float(u.min()) - half, float(u.max()) + half


def _oriented(ctx: _Context, normal, offset, cells) -> tuple[np.ndarray, float]:
    direction = np.array([normal[1], -normal[0]])
    u_lo, u_hi = _extent(ctx, cells, direction)
    if orient(normal, offset, u_lo, u_hi, ctx.floor_xy, ctx.fallback_xy) < 0:
        return -normal, -offset
    return normal, offset


def _pieces(ctx: _Context, cand: np.ndarray, alpha_m: float) -> list[_Piece]:
    vmap, opts = ctx.vmap, ctx.opts
    voxel = float(vmap.voxel_size)
    thresh = max(0.5 * voxel, min(opts.plane_distance_m, alpha_m))
    out = []
    for group in _groups(vmap, cand):
        for normal, offset, cells in _planes(ctx, group, thresh):
            direction = np.array([normal[1], -normal[0]])
            for run in _split(ctx.center_xy[cells] @ direction, opts.split_gap_m):
                part = cells[run]
                if part.size < opts.min_piece_cells:
                    continue
                n, c = _oriented(ctx, normal, offset, part)
                d = np.array([n[1], -n[0]])
                lo, hi = _extent(ctx, part, d)
                if hi - lo < opts.min_length_m:
                    continue
                out.append(_Piece(np.sort(part), n, c, lo, hi, int(_packed(vmap.ijk[part]).min())))
    out.sort(key=lambda p: p.key)
    return out


def _lines(pieces: list[_Piece], opts: WholeWallsConfig) -> list[list[int]]:
    """Pieces on one line facing one way, by smallest key: connected components of the pairs whose
    directions lie within ``merge_angle_deg`` and whose middles each lie within ``merge_offset_m`` of the
    other's line."""
    n = len(pieces)
    normal = np.array([p.normal for p in pieces]).reshape(n, 2)
    offset = np.array([p.offset for p in pieces])
    direction = np.stack([normal[:, 1], -normal[:, 0]], axis=1)
    mid = offset[:, None] * normal + (0.5 * np.array([p.u_lo + p.u_hi for p in pieces]))[:, None] * direction
    facing = normal @ normal.T >= np.cos(np.radians(opts.merge_angle_deg))
    off = np.abs(mid @ normal.T - offset[None, :]) <= opts.merge_offset_m  # [a, b]: a's middle on b's line
    rows, cols = np.nonzero(np.triu(facing & off & off.T, k=1))
    return _components(n, rows, cols)


def _components(n: int, rows: np.ndarray, cols: np.ndarray) -> list[list[int]]:
    """Connected components of the graph on nodes 0..n-1 with edges (rows[i], cols[i]), each sorted, in the
    order of their smallest node (union-find: a line holds a few pieces, a sparse graph costs more)."""
    parent = list(range(n))

    def root(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for a, b in zip(rows.tolist(), cols.tolist(), strict=True):
        ra, rb = root(a), root(b)
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)
    groups: dict[int, list[int]] = {}
    for i in range(n):
        groups.setdefault(root(i), []).append(i)
    return list(groups.values())


def _gap_reason(ctx: _Context, normal, offset, direction, u0: float, u1: float) -> tuple[bool, str]:
    """Whether a gap from u0 to u1 along the line is bridged, and why (module doc)."""
    if u1 - u0 > ctx.opts.max_bridge_m:
        return False, "too long"

    def inside(xy: np.ndarray, s_lo: float, s_hi: float) -> bool:
        if not xy.shape[0]:
            return False
        s = xy @ normal - offset
        u = xy @ direction
        return bool(np.any((u > u0) & (u < u1) & (s >= s_lo) & (s <= s_hi)))

    voxel = float(ctx.vmap.voxel_size)
    if inside(ctx.floor_xy, -ctx.opts.passage_depth_m - voxel, -ctx.opts.passage_depth_m + voxel):
        return False, "passage"
    if inside(ctx.opening_xy, -voxel, voxel):
        return True, "door/window"
    if inside(ctx.other_xy, voxel, ctx.opts.front_depth_m):
        return True, "furniture"
    return True, "unscanned"


def _assemble(ctx: _Context, pieces: list[_Piece]):
    """Runs of one line's pieces (bridged gaps joined), each as (cells, piece segments, gaps (a, b, bridged,
    reason)); the line is the pieces' joint fit."""
    if len(pieces) == 1:
        normal, offset = pieces[0].normal, pieces[0].offset
    else:
        normal, offset = _line_fit(ctx.xy[np.concatenate([p.cells for p in pieces])])
        if float(normal @ pieces[0].normal) < 0:
            normal, offset = -normal, -offset
    direction = np.array([normal[1], -normal[0]])
    foot = offset * normal
    spans = sorted(((*_extent(ctx, p.cells, direction), k) for k, p in enumerate(pieces)), key=lambda t: t)
    runs: list[tuple[list[int], list[tuple[float, float]], list]] = []
    hi = -np.inf
    for lo, p_hi, k in spans:
        if runs and lo <= hi + ctx.opts.split_gap_m:
            runs[-1][0].append(k)
            runs[-1][1].append((lo, p_hi))
        else:
            bridged, reason = (False, "") if not runs else _gap_reason(ctx, normal, offset, direction, hi, lo)
            if runs:
                gap = (tuple(foot + hi * direction), tuple(foot + lo * direction), bridged, reason)
                if bridged:
                    runs[-1][0].append(k)
                    runs[-1][1].append((lo, p_hi))
                    runs[-1][2].append(gap)
                else:
                    runs[-1][2].append(gap)  # kept: recorded on the run before it
                    runs.append(([k], [(lo, p_hi)], []))
            else:
                runs.append(([k], [(lo, p_hi)], []))
        hi = max(hi, p_hi)
    out = []
    for members, segs, gaps in runs:
        run_cells = np.sort(np.concatenate([pieces[k].cells for k in members]))
        seg_xy = tuple(
            (*(float(v) for v in foot + lo * direction), *(float(v) for v in foot + h * direction))
            for lo, h in segs
        )
        out.append((run_cells, seg_xy, gaps, _on_own_plane(ctx, [pieces[k] for k in members], run_cells)))
    return out


def _on_own_plane(ctx: _Context, pieces: list[_Piece], cells: np.ndarray) -> np.ndarray:
    """(n,) bool: the cells ``cells`` (sorted) whose mean lies within ``thin_distance_m`` of their own
    piece's plane: a wall with a step (a pillar face, a thicker stretch) keeps every piece's surface
    although the joint line passes beside it."""
    out = np.zeros(cells.size, dtype=bool)
    for p in pieces:
        near = np.abs(ctx.xy[p.cells] @ p.normal - p.offset) <= ctx.opts.thin_distance_m
        out[np.searchsorted(cells, p.cells[near])] = True
    return out


def _tilt_deg(xyz: np.ndarray) -> float:
    """How far the 3D plane of ``xyz`` (its smallest principal axis as normal) leans from vertical, degrees."""
    _, vecs = np.linalg.eigh(_biased_cov((xyz - xyz.mean(axis=0)).T))
    return float(np.degrees(np.arcsin(min(1.0, abs(vecs[2, 0])))))


def _beside(
    u_cell: np.ndarray, k_cell: np.ndarray, u_obst: np.ndarray, k_obst: np.ndarray, dk: int, reach: float
) -> np.ndarray:
    """(n,) bool: the wall cells (``u_cell`` along the wall, layer ``k_cell``) with an obstacle cell
    (``u_obst``, ``k_obst``) in layer k + ``dk`` whose centre lies less than ``reach`` from theirs along
    the wall.

    One sorted search for all layers: the obstacles ordered by (layer, u) under the key layer * span + u,
    each wall cell's nearest obstacles of its layer k + dk are the two around its own key."""
    out = np.zeros(u_cell.size, dtype=bool)
    if u_obst.size == 0 or u_cell.size == 0:
        return out
    u0 = min(float(u_cell.min()), float(u_obst.min()))
    span = 4.0 * (max(float(u_cell.max()), float(u_obst.max())) - u0 + reach + 1.0)
    order = np.lexsort((u_obst, k_obst))
    u_sorted, k_sorted = u_obst[order], k_obst[order].astype(np.int64)
    keys = k_sorted * span + (u_sorted - u0)
    want = k_cell.astype(np.int64) + dk
    i = np.searchsorted(keys, want * span + (u_cell - u0))
    gap = np.full(u_cell.size, np.inf)
    for j in (i - 1, i):
        ok = (j >= 0) & (j < keys.size)
        jj = np.clip(j, 0, keys.size - 1)
        ok &= k_sorted[jj] == want
        gap = np.where(ok, np.minimum(gap, np.abs(u_cell - u_sorted[jj])), gap)
    out[gap < reach] = True
    return out


def _hidden(ctx: _Context, cells: np.ndarray, normal, offset) -> np.ndarray:
    """(n,) bool: the wall cells ``cells`` with an obstacle cell in front of them: its mean from
    ``thin_distance_m`` and half a cell behind the line (a door, window or picture in the wall's own surface
    band: a cell's points reach half a cell beyond its mean) to ``hidden_depth_m`` in front of it, in the
    same layer, its footprint along the wall overlapping theirs by more than half a cell; or a fixture's
    edge in them (:func:`_fixture_edges`)."""
    vmap, band_m = ctx.vmap, ctx.opts.thin_distance_m
    voxel = float(vmap.voxel_size)
    direction = np.array([normal[1], -normal[0]])
    s = ctx.xy[ctx.obstacle] @ normal - offset
    keep = (s >= -band_m - 0.5 * voxel) & (s <= ctx.opts.hidden_depth_m)
    near, s = ctx.obstacle[keep], s[keep]
    if near.size == 0:
        return np.zeros(cells.size, dtype=bool)
    # footprints (a cell's extent along the wall) overlapping by more than half a cell
    reach = voxel * (abs(direction[0]) + abs(direction[1])) - 0.5 * voxel
    u_cell = ctx.center_xy[cells] @ direction
    u_obst = ctx.center_xy[near] @ direction
    k_cell, k_obst = vmap.ijk[cells, 2], vmap.ijk[near, 2]
    out = _beside(u_cell, k_cell, u_obst, k_obst, 0, reach)
    edge = _fixture_edges(vmap, near, s <= band_m)
    for dk in (1, -1):  # the wall cell below a fixture's cell, and above it
        out |= _beside(u_cell, k_cell, u_obst[edge], k_obst[edge], dk, reach)
    return out


def _fixture_edges(vmap: VoxelMap, near: np.ndarray, in_band: np.ndarray) -> np.ndarray:
    """(n,) bool over the obstacle cells ``near``: the fixtures in the wall's band (``in_band``: a door,
    window, picture, curtain or screen flush with it or set into it) of at least 3 points.  The map labels a cell by the
    majority of its points, so the wall cell just below or above a fixture's cell may hold the fixture's
    edge although it reads as wall.  The wall cells beside a fixture in its own layer keep the half-cell
    footprint rule of :func:`_hidden` (``docs/wall_model.md`` has the measure of both choices)."""
    return in_band & (vmap.count[near] >= 3)


def _filled_ends(vmap: VoxelMap, cells: np.ndarray) -> np.ndarray:
    """(n,) bool: False for the cells of the top (bottom) layer of surface cells ``cells`` whose points stay
    in the cell's lower (upper) half: the surface ends where the wall does, not at the voxel's edge.

    A cell's points span its mean z plus and minus sqrt(3) standard deviations (a uniform slab); cells
    of fewer than 3 points tell nothing and stay.  Only the wall's outer layers are cut: a missing cell
    above one inside the wall is a gap of the scan, not the wall's end.
    """
    if cells.size == 0:
        return np.zeros(0, dtype=bool)
    voxel = float(vmap.voxel_size)
    k = vmap.ijk[cells, 2]
    bottom = float(vmap.origin[2]) + k.astype(np.float64) * voxel
    half = np.sqrt(3.0 * np.maximum(vmap.cov[cells, 5].astype(np.float64), 0.0))
    z = vmap.mean[cells, 2].astype(np.float64)
    sure = vmap.count[cells] >= 3
    low_top = (k == k.max()) & sure & (z + half < bottom + 0.5 * voxel)
    high_bottom = (k == k.min()) & sure & (z - half > bottom + 0.5 * voxel)
    return ~(low_top | high_bottom)


def _wall(
    ctx: _Context, cells: np.ndarray, own: np.ndarray, thick: np.ndarray, line: tuple[np.ndarray, float]
) -> Wall | None:
    """The wall of a run's ``cells`` (sorted) on their joint ``line`` (:func:`_line_fit`), or None."""
    vmap, opts = ctx.vmap, ctx.opts
    voxel = float(vmap.voxel_size)
    normal, offset = _oriented(ctx, *line, cells)
    dist = ctx.xy[cells] @ normal - offset
    on_line = (np.abs(dist) <= opts.thin_distance_m) | own
    # The surface is a subset of the cells on the line: too few of them can make no wall.
    if np.count_nonzero(on_line) < max(opts.min_piece_cells, opts.min_surface_cells):
        return None
    direction = np.array([normal[1], -normal[0]])
    # The wall's extent is that of all its cells on the line; its surface leaves out the cells behind
    # furniture standing against it (within hidden_depth_m), which no image can use.
    u_lo, u_hi = _extent(ctx, cells[on_line], direction)
    if u_hi - u_lo < opts.min_length_m:
        return None
    k = vmap.ijk[cells[on_line], 2].astype(np.float64)
    z0 = float(vmap.origin[2])
    if _tilt_deg(vmap.mean[cells[on_line]].astype(np.float64)) > opts.max_tilt_deg:
        return None
    surface = on_line.copy()
    surface[on_line] = ~_hidden(ctx, cells[on_line], normal, offset)
    surface[surface] = _filled_ends(vmap, cells[surface])
    if np.count_nonzero(surface) < opts.min_surface_cells:
        return None
    foot = offset * normal
    d_thin = dist[surface]
    return Wall(
        p0=foot + u_lo * direction,
        p1=foot + u_hi * direction,
        normal=normal.copy(),
        z_min=z0 + float(k.min()) * voxel,
        z_max=z0 + (float(k.max()) + 1.0) * voxel,
        thin_ijk=sorted_ijk(vmap.ijk[cells[surface]]),
        thick_ijk=sorted_ijk(vmap.ijk[thick]),
        rms_m=float(np.sqrt(np.mean(d_thin * d_thin))),
        inliers=int(np.count_nonzero(surface)),
    )


def whole_walls(
    vmap: VoxelMap,
    alpha_m: float,
    surface_labels: tuple[int, ...] = (NYU40_WALL,),
    options: WholeWallsConfig | None = None,
) -> WholeWalls:
    """The whole walls of ``vmap`` (module doc), B_other as Algorithm 1's, and how they were merged.

    ``alpha_m`` bounds the plane fit and the thick sets; there is no random choice.
    Raises :class:`SceneError` if the map has no cell of ``surface_labels``.
    """
    opts = options or WholeWallsConfig()
    if alpha_m <= 0:
        raise SceneError(f"scene {vmap.scene_id}: wall thick-set threshold alpha must be > 0, got {alpha_m}")
    cand = np.flatnonzero(np.isin(vmap.semantic, np.asarray(surface_labels)))
    if cand.size == 0:
        names = ", ".join(str(v) for v in surface_labels)
        raise SceneError(f"scene {vmap.scene_id}: no cells labelled as a wall surface (NYU40 ids {names})")
    xy_all = vmap.mean[:, :2].astype(np.float64)
    floor_sel = vmap.semantic == NYU40_FLOOR
    floor_xy = xy_all[floor_sel]
    fallback_xy = floor_xy.mean(axis=0) if floor_xy.shape[0] else xy_all.mean(axis=0)
    opening = np.isin(vmap.semantic, np.asarray(_OPENING_LABELS))
    obstacle = np.flatnonzero(
        ~np.isin(vmap.semantic, np.array([*surface_labels, NYU40_FLOOR, NYU40_CEILING, 0]))
    )
    normals = np.zeros((len(vmap), 2))
    normals[cand] = _cell_normals(vmap, cand)
    ctx = _Context(
        vmap,
        opts,
        xy_all,
        vmap.centers()[:, :2],
        normals,
        floor_xy,
        fallback_xy,
        xy_all[opening],
        xy_all[obstacle[~opening[obstacle]]],
        obstacle,
    )

    pieces = _pieces(ctx, cand, alpha_m)
    built = []
    for line in _lines(pieces, opts):
        built += _assemble(ctx, [pieces[k] for k in line])
    claimed = np.zeros(len(vmap), dtype=bool)
    for cells, *_ in built:
        claimed[cells] = True
    # Unclaimed wall cells join the thick set of the nearest wall line within alpha (inside its extent).
    loose = cand[~claimed[cand]]
    lines = []
    for cells, *_ in built:
        n, c = _line_fit(xy_all[cells])
        d = np.array([n[1], -n[0]])
        lo, hi = _extent(ctx, cells, d)
        lines.append((n, c, d, lo, hi))
    best = np.full(loose.size, -1)
    best_d = np.full(loose.size, np.inf)
    lxy = ctx.center_xy[loose]
    for w, (n, c, d, lo, hi) in enumerate(lines):
        dist = np.abs(xy_all[loose] @ n - c)
        u = lxy @ d
        ok = (dist < alpha_m) & (u >= lo) & (u <= hi) & (dist < best_d)
        best[ok], best_d[ok] = w, dist[ok]

    made = []
    in_thick = np.zeros(len(vmap), dtype=bool)
    for w, (cells, segs, gaps, own) in enumerate(built):
        thick = np.union1d(cells, loose[best == w])
        wall = _wall(ctx, cells, own, thick, lines[w][:2])
        if wall is not None:
            made.append((int(_packed(wall.thin_ijk).min()), wall, segs, gaps))
            in_thick[thick] = True
    made.sort(key=lambda t: t[0])
    wallset = WallSet(
        walls=tuple(t[1] for t in made),
        other_ijk=other_cells(vmap, in_thick),
        voxel_size=float(vmap.voxel_size),
        origin=np.asarray(vmap.origin, dtype=np.float64).copy(),
        floor_z=float(vmap.floor_z),
    )
    gap_records = tuple(
        WallGap(i, tuple(map(float, a)), tuple(map(float, b)), bridged, reason)
        for i, (_, _, _, gaps) in enumerate(made)
        for a, b, bridged, reason in gaps
    )
    return WholeWalls(wallset, tuple(t[2] for t in made), gap_records)


def merge_record(result: WholeWalls) -> list[dict]:
    """Per wall of ``result``: its ``pieces`` ([x0, y0, x1, y1], metres, rounded to the millimetre) and its
    ``gaps`` (``a``, ``b``, ``bridged``, ``reason``): the plain data of ``wall_merges.json``."""

    def mm(values) -> list[float]:
        return [round(float(v), 3) for v in values]

    out: list[dict] = [
        {"id": i, "pieces": [mm(p) for p in pieces], "gaps": []} for i, pieces in enumerate(result.pieces)
    ]
    for g in result.gaps:
        out[g.wall]["gaps"].append({"a": mm(g.a), "b": mm(g.b), "bridged": g.bridged, "reason": g.reason})
    return out
