"""A live scene: one scoring method's scores of one map, kept equal to a full recompute while the map changes.

``LiveScene(vmap, config, alpha_m, method="paper")`` scores the grid once; ``update(changes)`` rescores only the
entries the change can affect, and afterwards :meth:`LiveScene.score_grid` equals :func:`recompute` on
the final map bit for bit (which entries, and why: docs/scoring.md, "The live rescoring").
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..config import Config
from ..errors import ProjscoreError
from ..methods import Method, get_method
from ..methods.base import paper_walls
from ..query import QueryResult, best_pose_grid, best_pose_pso
from ..reach import build_reach
from ..score import (
    PoseScorer,
    SinglePoseScorer,
    YawBest,
    empty_yaw_best,
    grid_spec,
    score_grid,
    search_walls,
    select_cells,
    surface_record,
    surfaces_frame,
    wall_bounds,
)
from ..types import NYU40_CEILING, NYU40_FLOOR, ReachMap, ScoreGrid, VoxelMap, WallSet
from ..visibility import build_plan_occluders
from ..walls import sorted_ijk
from .changes import CellChanges, apply_changes, cell_keys
from .raycast import plan_may_change, rays_through_boxes, updated_scene, visible_many

_BEST_FIELDS = ("wall", "size", "r0", "c0", "factor", "score")


def resolve_method(method: str | Method) -> Method:
    """A :class:`Method` from its name (or the method itself)."""
    return get_method(method) if isinstance(method, str) else method


def recompute(
    vmap: VoxelMap, config: Config, alpha_m: float, method: str | Method = "paper"
) -> tuple[ScoreGrid, pd.DataFrame]:
    """The full recompute of one map under ``method``: walls, reach, a fresh scorer and the whole score grid."""
    m = resolve_method(method)
    config = m.configure(config)
    walls = m.extract(vmap, config, alpha_m)
    reach = build_reach(vmap, config.reach)
    scorer = PoseScorer(walls, reach, config.score, config.projector)
    return score_grid(scorer, config.score)


@dataclass
class UpdateReport:
    """What one :meth:`LiveScene.update` did."""

    cells: int
    """Cells written or removed by the change."""
    obstacle_cells: int
    """Voxels whose obstacle status changed (|O|)."""
    walls_extracted: bool
    """True when the change touched a cell the method's wall extraction reads, so the walls were extracted again."""
    walls_changed: tuple[int, ...]
    """New ids of the walls that are new or changed (a wall that only moved in the order is not changed)."""
    full_rescore: bool
    reason: str
    positions: int
    """Grid positions of the new grid."""
    rays_tested: int
    """Segments through a changed voxel, cast before and after."""
    positions_changed: int
    """Positions with some changed segment, a changed wall, or changed reachability."""
    poses_rescored: int
    """(position, yaw) entries scored again in full."""
    seconds: float
    times: dict[str, float] = field(default_factory=dict)


class LiveScene:
    """The walls, reach map, scorer and score grid of one changing map (see the module doc)."""

    def __init__(
        self,
        vmap: VoxelMap,
        config: Config,
        alpha_m: float,
        score: bool = True,
        method: str | Method = "paper",
    ) -> None:
        """Build everything for ``vmap`` under the scoring ``method`` (its name or the :class:`Method`);
        ``score=False`` leaves the grid unscored (PSO queries only)."""
        self.method = resolve_method(method)
        self.config = config = self.method.configure(config)
        self.alpha_m = float(alpha_m)
        self.vmap = vmap
        self.walls = self.method.extract(vmap, config, self.alpha_m)
        self.reach = build_reach(vmap, config.reach)
        self.scorer = PoseScorer(self.walls, self.reach, config.score, config.projector)
        k = int(config.score.angles)
        self.yaws = 2.0 * np.pi * np.arange(k) / k
        self.scored = False
        self._load_query_kernels()
        if score:
            self.score_all()

    def _load_query_kernels(self) -> None:
        """Score one pose with the single-pose scorer, alone and in batches (a workspace pool made, then
        grown), so that the first PSO query does not wait for its compiled kernels to load (about 50 ms
        from numba's cache; a robot asks right after start-up)."""
        probe = self.reach.middle_reachable_xy()
        if probe is not None:
            fast = SinglePoseScorer(self.scorer)
            fast.best_per_yaw(*probe, self.yaws[:1])
            for slot in (0, 1):
                fast.best_per_yaw_many([probe[0]], [probe[1]], self.yaws[:1], [0, 1], [0.0], slots=[slot])

    # ------------------------------------------------------------ construction

    @classmethod
    def from_map_file(
        cls,
        path: str | Path,
        config: Config,
        alpha_m: float,
        score: bool = True,
        method: str | Method = "paper",
    ) -> LiveScene:
        """A live scene of a ``map.npz``."""
        from ..io.maps import load_voxel_map

        return cls(load_voxel_map(Path(path)), config, alpha_m, score=score, method=method)

    def _spec(self, reach: ReachMap) -> tuple[np.ndarray, tuple[int, int]]:
        return grid_spec(reach, self.config.score.step_m)

    def _positions(self, origin: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        """(H, W) x and y of the grid points as :func:`projscore.score.score_grid` computes them."""
        step = self.config.score.step_m
        h, w = shape
        xs = np.array([float(origin[0] + ix * step) for ix in range(w)])
        ys = np.array([float(origin[1] + iy * step) for iy in range(h)])
        return np.meshgrid(xs, ys)

    def score_all(self) -> None:
        """Score every grid position with the current scorer (and keep each position's visibility)."""
        self.origin, self.shape = self._spec(self.reach)
        self.best = _empty_best(self.shape, self.yaws.size)
        self.xs, self.ys = self._positions(self.origin, self.shape)
        n_bytes = _n_bytes(self.scorer)
        self.in_range = np.zeros((*self.shape, n_bytes), dtype=np.uint8)
        self.usable = np.zeros((*self.shape, n_bytes), dtype=np.uint8)
        for iy in range(self.shape[0]):
            for ix in range(self.shape[1]):
                self._score_position(iy, ix)
        self.scored = True

    def _score_position(self, iy: int, ix: int) -> None:
        """Score one position in full: its in-range and usable cells (kept) and its best per yaw.

        The usable cells are those the scorer's :meth:`~projscore.score.PoseScorer.best_per_yaw` tests, for
        every candidate wall (in range: the tilt and reach rule; usable: also visible; a cell the floor-plan
        test drops is hidden, as its ray would find).  Searching every candidate wall on them gives
        best_per_yaw's result (which only skips walls that provably score less).
        """
        sc = self.scorer
        x, y = float(self.xs[iy, ix]), float(self.ys[iy, ix])
        n_cells = sc.cells.thin.shape[0]
        in_range = np.zeros(n_cells, dtype=bool)
        usable = np.zeros(n_cells, dtype=bool)
        best = empty_yaw_best(self.yaws.size)
        cand = sc.candidate_walls(x, y) if sc.reachable(x, y) else np.zeros(0, np.int64)
        if cand.size:
            idx_all, _t, _o = select_cells(
                cand, sc.cells, x, y, sc.projector, sc.cell_reach_m, sc.scene.slabs, sc.plan, False
            )
            in_range[idx_all] = True
            idx, targets, owner = sc.candidate_cells(x, y, cand)
            if idx.size:
                usable[idx] = sc.visible(x, y, targets, owner)
                search_walls(cand, usable, sc.cells, x, y, sc.projector, self.yaws, sc.rule, best)
        self.in_range[iy, ix] = np.packbits(in_range)
        self.usable[iy, ix] = np.packbits(usable)
        self._store(iy, ix, best)

    def _store(self, iy: int, ix: int, best: YawBest, sel: np.ndarray | None = None) -> None:
        for name in _BEST_FIELDS:
            if sel is None:
                self.best[name][iy, ix] = getattr(best, name)
            else:
                self.best[name][iy, ix, sel] = getattr(best, name)

    def _yaw_best(self, iy: int, ix: int) -> YawBest:
        return YawBest(*(self.best[name][iy, ix].copy() for name in _BEST_FIELDS))

    # ------------------------------------------------------------ results

    def score_grid(self) -> ScoreGrid:
        """The live :class:`ScoreGrid` (equal to ``score_grid`` of a fresh scorer on the current map)."""
        self._need_scores()
        score = self.best["score"].astype(np.float32)
        wall_id = self.best["wall"].astype(np.int16)
        none = ~(self.best["wall"] >= 0).any(axis=2)
        score[none] = 0.0
        wall_id[none] = -1
        step = float(self.config.score.step_m)
        return ScoreGrid(origin_xy=self.origin, step_m=step, yaw_rad=self.yaws, score=score, wall_id=wall_id)

    def surfaces(self) -> pd.DataFrame:
        """The live surfaces table (the columns and row order of ``score_grid``'s)."""
        self._need_scores()
        records = []
        for iy, ix in zip(*np.nonzero((self.best["wall"] >= 0).any(axis=2))):
            best = self._yaw_best(iy, ix)
            x, y = float(self.xs[iy, ix]), float(self.ys[iy, ix])
            records.append(surface_record(self.scorer, ix, iy, x, y, self.yaws, best))
        return surfaces_frame(records)

    def _need_scores(self) -> None:
        if not self.scored:
            raise ProjscoreError("live scene: the score grid was not computed (built with score=False)")

    def query(
        self,
        near_xy: tuple[float, float],
        radius_m: float,
        user_xy: tuple[float, float] | None = None,
        method: str = "grid",
        max_evaluations: int = 1000,
    ) -> QueryResult:
        """The best pose within ``radius_m`` of ``near_xy``: from the live grid, or by PSO on the live scorer."""
        cfg = self.config
        if method == "grid":
            return best_pose_grid(
                self.score_grid(), self.surfaces_near(near_xy, radius_m), near_xy, radius_m, self.reach, user_xy,
                cfg.query, cfg.projector,
            )  # fmt: skip
        if method == "pso":
            return best_pose_pso(
                self.scorer, near_xy, radius_m, cfg.query, cfg.projector, seed=cfg.seed, user_xy=user_xy,
                max_evaluations=max_evaluations, reach=self.reach,
            )  # fmt: skip
        raise ProjscoreError(f"live query: unknown method {method!r}; known: grid, pso")

    def surfaces_near(self, near_xy: tuple[float, float], radius_m: float) -> pd.DataFrame:
        """The surfaces rows of the positions within ``radius_m`` of ``near_xy`` (what a grid query reads)."""
        self._need_scores()
        inside = np.hypot(self.xs - near_xy[0], self.ys - near_xy[1]) <= radius_m + 1e-9
        records = []
        for iy, ix in zip(*np.nonzero(inside & (self.best["wall"] >= 0).any(axis=2))):
            best = self._yaw_best(iy, ix)
            x, y = float(self.xs[iy, ix]), float(self.ys[iy, ix])
            surf = self.scorer.surfaces(x, y, best)
            sel = np.flatnonzero(best.wall >= 0)
            records.append(
                {
                    "ix": np.full(sel.size, ix), "iy": np.full(sel.size, iy), "k": sel,
                    "x": np.full(sel.size, x), "y": np.full(sel.size, y), "yaw_rad": self.yaws[sel],
                    "wall_id": best.wall[sel], "corners": surf["corners"][sel].reshape(sel.size, 12),
                    **{name: surf[name][sel] for name in ("area_m2", "diagonal_m", "distance_m", "incidence_rad")},
                    "score": best.score[sel],
                }
            )  # fmt: skip
        return surfaces_frame(records)

    # ------------------------------------------------------------ updates

    def update(self, changes: CellChanges) -> UpdateReport:
        """Apply ``changes`` to the map and bring walls, reach, scorer and scores up to date (exact)."""
        t_start = time.perf_counter()
        times: dict[str, float] = {}
        cfg = self.config
        old_vmap, old_walls, old_reach, old_scorer = self.vmap, self.walls, self.reach, self.scorer
        t0 = time.perf_counter()
        new_vmap = apply_changes(old_vmap, changes, cfg.ndt)
        touched = changes.touched_ijk()
        old_rows, new_rows = _rows_of(old_vmap, touched), _rows_of(new_vmap, touched)
        obstacle = _obstacle_changes(old_vmap, new_vmap, touched, old_rows, new_rows)
        times["apply_s"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        extract = self._walls_read(old_vmap, new_vmap, old_rows, new_rows)
        if extract:
            new_walls = self.method.extract(new_vmap, cfg, self.alpha_m)
        else:
            new_walls = dataclasses.replace(old_walls, other_ijk=_other_cells(new_vmap, old_walls))
        old_of_new = _match_walls(old_walls, new_walls)
        changed_walls = np.flatnonzero(old_of_new < 0)
        gone_walls = np.setdiff1d(np.arange(len(old_walls.walls)), old_of_new[old_of_new >= 0])
        times["walls_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        new_reach = build_reach(new_vmap, cfg.reach)
        times["reach_s"] = time.perf_counter() - t0

        report = UpdateReport(
            cells=changes.n_cells, obstacle_cells=int(len(obstacle)), walls_extracted=extract,
            walls_changed=tuple(int(i) for i in changed_walls), full_rescore=False, reason="", positions=0,
            rays_tested=0, positions_changed=0, poses_rescored=0, seconds=0.0, times=times,
        )  # fmt: skip
        t0 = time.perf_counter()
        renumbered = not np.array_equal(old_of_new, np.arange(len(new_walls.walls)))
        if (
            changed_walls.size
            or renumbered
            or gone_walls.size
            or not _same_float(old_walls.floor_z, new_walls.floor_z)
        ):
            new_scorer = PoseScorer(new_walls, new_reach, cfg.score, cfg.projector)
            reason = _scene_wide_change(old_scorer, new_scorer, old_of_new)
        else:
            new_scorer = self._updated_scorer(new_walls, new_reach, obstacle)
            reason = ""
        times["scorer_s"] = time.perf_counter() - t0
        self.vmap, self.walls, self.reach, self.scorer = new_vmap, new_walls, new_reach, new_scorer
        if not self.scored:
            report.seconds = time.perf_counter() - t_start
            return report
        t0 = time.perf_counter()
        if reason:
            report.full_rescore, report.reason = True, reason
            self.score_all()
            report.positions = report.positions_changed = int(np.prod(self.shape))
            report.poses_rescored = report.positions * self.yaws.size
        else:
            self._rescore(old_scorer, old_reach, obstacle, old_of_new, gone_walls, report)
        times["rescore_s"] = time.perf_counter() - t0
        report.seconds = time.perf_counter() - t_start
        return report

    def _walls_read(self, old: VoxelMap, new: VoxelMap, old_rows: np.ndarray, new_rows: np.ndarray) -> bool:
        """Can the change alter what Algorithm 1 returns (other than B_other)?

        Yes when it touches a surface candidate cell (the RANSAC reads them) or the floor height.  Floor cells
        are read only to orient each wall's normal (which side has more floor cells near it): a change of
        floor cells alone keeps the walls when every wall's orientation is decided the same way by the new
        floor cells with a margin of ``_ORIENT_MARGIN_M`` on every threshold.
        """
        if self.method.walls is not paper_walls:
            return True  # another wall model: extracted again, then matched wall by wall
        if not _same_float(old.floor_z, new.floor_z):
            return True
        wc = self.config.walls
        floor_touched = False
        for vm, rows in ((old, old_rows), (new, new_rows)):
            sem = vm.semantic[rows[rows >= 0]]
            if wc.semantics:
                surface = np.isin(sem, np.asarray(wc.surface_labels))
            else:
                surface = ~np.isin(sem, np.array([NYU40_FLOOR, NYU40_CEILING]))
            if surface.any():
                return True
            floor_touched |= bool((sem == NYU40_FLOOR).any())
        return floor_touched and not _orientations_hold(self.walls, old, new, old_rows, new_rows)

    def _updated_scorer(self, walls: WallSet, reach: ReachMap, obstacle: np.ndarray) -> PoseScorer:
        """The current scorer with the new B_other and reach map: equal to a fresh one (same walls)."""
        old = self.scorer
        new = object.__new__(PoseScorer)
        new.__dict__.update(old.__dict__)
        new.walls, new.reach = walls, reach
        if len(obstacle):
            reach_m = _scene_reach(old)
            new.scene, _ = updated_scene(old.scene, walls, obstacle, reach_m)
            if plan_may_change(old.plan, walls, obstacle):
                new.plan = build_plan_occluders(walls, old.optical_z)
        return new

    def _rescore(self, old_scorer, old_reach, obstacle, old_of_new, gone_walls, report: UpdateReport) -> None:
        """Rescore the entries the change can affect (see the module doc).

        ``old_of_new`` is the old id of each new wall (-1: new or changed), ``gone_walls`` the old ids no new
        wall matches; the kept results are renumbered to the new ids.
        """
        changed_walls = np.flatnonzero(old_of_new < 0)
        times = report.times
        scorer = self.scorer
        t0 = time.perf_counter()
        old_origin, old_shape, old_xs, old_ys = self.origin, self.shape, self.xs, self.ys
        origin, shape = self._spec(self.reach)
        xs, ys = self._positions(origin, shape)
        # Map the new grid onto the old one: a position is kept only when its coordinates are the same floats.
        step = self.config.score.step_m
        ox = np.rint((xs - old_origin[0]) / step).astype(np.int64)
        oy = np.rint((ys - old_origin[1]) / step).astype(np.int64)
        inside = (ox >= 0) & (ox < old_shape[1]) & (oy >= 0) & (oy < old_shape[0])
        same = np.zeros(shape, dtype=bool)
        same[inside] = (old_xs[oy[inside], ox[inside]] == xs[inside]) & (
            old_ys[oy[inside], ox[inside]] == ys[inside]
        )
        was = np.zeros(shape, dtype=bool)
        was[same] = old_reach.reachable_at(xs[same], ys[same])
        now = self.reach.reachable_at(xs, ys)
        kept = same & was & now
        gone = same & was & ~now
        full = now & ~kept  # newly reachable, or new coordinates: scored in full
        old_best, old_in_range, old_usable = self.best, self.in_range, self.usable
        self.origin, self.shape, self.xs, self.ys = origin, shape, xs, ys
        self.best = _empty_best(shape, self.yaws.size)
        n_bytes = _n_bytes(scorer)
        self.in_range = np.zeros((*shape, n_bytes), dtype=np.uint8)
        self.usable = np.zeros((*shape, n_bytes), dtype=np.uint8)
        for name in _BEST_FIELDS:
            self.best[name][kept] = old_best[name][oy[kept], ox[kept]]
        renumbered = not np.array_equal(old_of_new, np.arange(len(old_of_new)))
        if renumbered or gone_walls.size:  # kept results name the new ids (a gone wall's are rescored below)
            new_of_old = np.full(len(old_scorer.grids) + 1, -1, dtype=np.int64)
            new_of_old[old_of_new[old_of_new >= 0]] = np.flatnonzero(old_of_new >= 0)
            self.best["wall"][kept] = new_of_old[self.best["wall"][kept]]  # -1 stays -1 (the last entry)
        if changed_walls.size or gone_walls.size or renumbered:
            # walls changed: carry the unchanged walls' cells into the new cell numbering
            remap = _cell_remap(old_scorer, scorer, old_of_new)
            n_new = scorer.cells.thin.shape[0]
            for bits, old_bits in ((self.in_range, old_in_range), (self.usable, old_usable)):
                rows = np.unpackbits(
                    old_bits[oy[kept], ox[kept]], axis=1, count=old_scorer.cells.thin.shape[0]
                )
                moved = np.zeros((rows.shape[0], n_new), dtype=np.uint8)
                moved[:, remap >= 0] = rows[:, remap[remap >= 0]]
                bits[kept] = np.packbits(moved, axis=1)
            for iy, ix in np.argwhere(kept):  # positions where a changed wall is a candidate, before or after
                x, y = float(xs[iy, ix]), float(ys[iy, ix])
                if (
                    np.isin(old_scorer.candidate_walls(x, y), gone_walls).any()
                    or np.isin(scorer.candidate_walls(x, y), changed_walls).any()
                ):
                    full[iy, ix] = True
        else:
            self.in_range[kept] = old_in_range[oy[kept], ox[kept]]
            self.usable[kept] = old_usable[oy[kept], ox[kept]]
        report.positions = int(np.prod(shape))
        times["bookkeeping_s"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        kept_ij = np.argwhere(kept & ~full)
        pos = np.column_stack([xs[kept_ij[:, 0], kept_ij[:, 1]], ys[kept_ij[:, 0], kept_ij[:, 1]]])
        cells = scorer.cells
        p, j, w = rays_through_boxes(
            pos, scorer.optical_z, cells, scorer.cell_reach_m, obstacle, np.asarray(self.walls.origin),
            scorer.voxel_size,
        )  # fmt: skip
        # Only the segments the scorer tests matter: those to in-range cells.
        if p.size:
            rng_bits = self.in_range[kept_ij[p, 0], kept_ij[p, 1], j >> 3]
            sel = ((rng_bits >> (7 - (j & 7))) & 1).astype(bool)
            p, j, w = p[sel], j[sel], w[sel]
        times["dependency_s"] = time.perf_counter() - t0
        report.rays_tested = int(p.size)
        changed: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        if p.size:
            t0 = time.perf_counter()
            origins = np.column_stack([pos, np.full(len(pos), scorer.optical_z)])
            targets = np.column_stack([cells.cell_xy[j], cells.cell_z[j]])
            after = visible_many(origins, p, targets, w, scorer.scene)
            iy_p, ix_p = kept_ij[p, 0], kept_ij[p, 1]
            bit = (7 - (j & 7)).astype(np.uint8)
            before = ((self.usable[iy_p, ix_p, j >> 3] >> bit) & 1).astype(bool)
            diff = before != after
            # Write the new outcomes into the kept visibility bits.
            np.bitwise_xor.at(
                self.usable, (iy_p[diff], ix_p[diff], j[diff] >> 3), (1 << bit[diff]).astype(np.uint8)
            )
            times["rays_s"] = time.perf_counter() - t0
            order = np.argsort(p[diff], kind="stable")
            pd_, wd, jd = p[diff][order], w[diff][order], j[diff][order]
            starts = np.flatnonzero(np.r_[True, pd_[1:] != pd_[:-1]]) if pd_.size else np.zeros(0, np.int64)
            ends = np.r_[starts[1:], pd_.size]
            for a, b in zip(starts, ends):
                changed[int(pd_[a])] = (wd[a:b], jd[a:b])
        t0 = time.perf_counter()
        rescored = 0
        for iy, ix in np.argwhere(full):
            self._score_position(iy, ix)
            rescored += self.yaws.size
        for q, (walls, flat) in changed.items():
            iy, ix = kept_ij[q]
            rescored += self._merge(iy, ix, walls, flat)
        times["search_s"] = time.perf_counter() - t0
        report.positions_changed = int(full.sum() + len(changed) + gone.sum())
        report.poses_rescored = rescored

    def _merge(self, iy: int, ix: int, ray_wall: np.ndarray, ray_cell: np.ndarray) -> int:
        """New result at one position where the rays to cells ``ray_cell`` (of walls ``ray_wall``) changed.

        Returns the yaws scored in full.  Wall ``i``'s result at yaw ``k`` reads only the usable cells in the
        columns of its yaw window (:func:`projscore.score.wall_bounds`; taken on the crop of all its thin
        cells, which holds the window of every crop of usable cells), so a (wall, yaw) whose window holds no
        changed column keeps its result.
        """
        scorer = self.scorer
        cells = scorer.cells
        x, y = float(self.xs[iy, ix]), float(self.ys[iy, ix])
        cand = np.intersect1d(np.unique(ray_wall), scorer.candidate_walls(x, y))
        if cand.size == 0:
            return 0
        k = self.yaws.size
        touched = np.zeros((cand.size, k), dtype=bool)  # (wall, yaw) results that may have changed
        win_lo, win_hi, fub = np.empty(k, np.int64), np.empty(k, np.int64), np.empty(k)
        for a, i in enumerate(cand):
            col = (ray_cell[ray_wall == i] - cells.grid_off[i]) % cells.nu[i]
            _r_lo, _r_hi, c_lo, _c_hi = wall_bounds(
                i,
                cells.thin,
                cells,
                x,
                y,
                scorer.projector,
                self.yaws,
                scorer.rule.focus,
                win_lo,
                win_hi,
                fub,
            )
            lo, hi = win_lo + c_lo, win_hi + c_lo
            touched[a] = ((col[None, :] >= lo[:, None]) & (col[None, :] <= hi[:, None])).any(axis=1)
        yaw_sel = np.flatnonzero(touched.any(axis=0))
        if yaw_sel.size == 0:
            return 0
        keep = touched[:, yaw_sel].any(axis=1)
        cand, touched = cand[keep], touched[keep][:, yaw_sel]
        old = self._yaw_best(iy, ix)
        old_sub = YawBest(*(getattr(old, name)[yaw_sel] for name in _BEST_FIELDS))
        # Yaws whose best wall may have changed its result: there the changed walls must beat the old best.
        hit = np.zeros(yaw_sel.size, dtype=bool)
        for a, i in enumerate(cand):
            hit |= (old_sub.wall == i) & touched[a]
        new = YawBest(*(getattr(old_sub, name).copy() for name in _BEST_FIELDS))
        empty = empty_yaw_best(yaw_sel.size)
        for name in _BEST_FIELDS:
            getattr(new, name)[hit] = getattr(empty, name)[hit]
        usable = np.unpackbits(self.usable[iy, ix], count=cells.thin.shape[0]).astype(bool)
        search_walls(cand, usable, cells, x, y, scorer.projector, self.yaws[yaw_sel], scorer.rule, new)
        wins = (new.score > old_sub.score) | (
            (new.score == old_sub.score) & (new.wall >= 0) & (new.wall <= old_sub.wall)
        )
        redo = hit & ~wins
        if redo.any():  # those yaws over every candidate wall (the other walls' cells are kept too)
            every = scorer.candidate_walls(x, y)
            sub = empty_yaw_best(int(redo.sum()))
            search_walls(
                every, usable, cells, x, y, scorer.projector, self.yaws[yaw_sel[redo]], scorer.rule, sub
            )
            for name in _BEST_FIELDS:
                getattr(new, name)[redo] = getattr(sub, name)
        self._store(iy, ix, new, yaw_sel)
        return int(redo.sum())


# ---------------------------------------------------------------- helpers


def _band(xy: np.ndarray, n: np.ndarray, offset: float, d: np.ndarray, u_lo: float, u_hi: float):
    """(maybe, sure, s): floor cells perhaps / surely in a wall's orientation band, and their signed distance."""
    e = _ORIENT_MARGIN_M
    s, u = xy @ n - offset, xy @ d
    maybe = (u >= u_lo - e) & (u <= u_hi + e) & (np.abs(s) <= _BAND_M + e)
    sure = (u >= u_lo + e) & (u <= u_hi - e) & (np.abs(s) <= _BAND_M - e)
    return maybe, sure, s


def _cell_remap(old: PoseScorer, new: PoseScorer, old_of_new: np.ndarray) -> np.ndarray:
    """(C_new,) the old flat index of each new wall cell of an unchanged wall (-1: a changed wall's cell)."""
    out = np.full(new.cells.thin.shape[0], -1, dtype=np.int64)
    for i, j in enumerate(old_of_new.tolist()):
        if j < 0:
            continue
        a, b = new.cells.grid_off[i], new.cells.grid_off[i + 1]
        out[a:b] = np.arange(old.cells.grid_off[j], old.cells.grid_off[j] + (b - a))
    return out


_ORIENT_MARGIN_M = 1e-6
"""Margin on the orientation thresholds of :func:`_orientations_hold`, metres (far above float rounding)."""
_BAND_M = 1.0
"""``walls._NORMAL_BAND_M``: floor cells up to this far from a wall decide which side is the room."""


def _orientations_hold(
    walls: WallSet, old: VoxelMap, new: VoxelMap, old_rows: np.ndarray, new_rows: np.ndarray
) -> bool:
    """After a change of floor cells (rows ``old_rows`` of ``old``, ``new_rows`` of ``new``; -1: absent), does
    ``extract_walls`` still orient every wall's normal the same way?

    ``walls.orient`` counts the floor cells in a band by the wall on each side (on the oriented wall it must
    give +1), and only on a tie looks at the floor centroid.  A wall holds when no touched floor cell is near
    its band and its counts are not a tie (or the centroid stays on its side), or when the new floor cells
    decide it towards its normal outright; every comparison with a margin of ``_ORIENT_MARGIN_M``.
    """
    e = _ORIENT_MARGIN_M
    floor_new = new.mean[new.semantic == NYU40_FLOOR, :2].astype(np.float64)
    floor_old = old.mean[old.semantic == NYU40_FLOOR, :2].astype(np.float64)
    if floor_new.shape[0] == 0 or floor_old.shape[0] == 0:
        return False
    moved = [
        vm.mean[rows[(rows >= 0)][vm.semantic[rows[rows >= 0]] == NYU40_FLOOR], :2].astype(np.float64)
        for vm, rows in ((old, old_rows), (new, new_rows))
    ]
    moved_xy = np.concatenate(moved)
    centroids = (floor_old.mean(axis=0), floor_new.mean(axis=0))
    for w in walls.walls:
        n = np.asarray(w.normal, dtype=np.float64)
        d = np.array([n[1], -n[0]])
        line = (
            n,
            float(n @ np.asarray(w.p0)),
            d,
            *sorted((float(np.asarray(w.p0) @ d), float(np.asarray(w.p1) @ d))),
        )
        maybe, sure, s_new = _band(floor_new, *line)
        if np.count_nonzero(sure & (s_new > e)) > np.count_nonzero(maybe & (s_new < e)):
            continue  # the new floor decides it towards the normal
        if moved_xy.shape[0] and _band(moved_xy, *line)[0].any():
            return False
        # Same counts as before; a tie (or a near tie) is decided by the centroid: it must stay on the normal's side.
        if not all(float(c @ n - line[1]) >= e for c in centroids):
            return False
    return True


def _n_bytes(scorer: PoseScorer) -> int:
    return (int(scorer.cells.thin.shape[0]) + 7) // 8


def _empty_best(shape: tuple[int, int], n_yaw: int) -> dict[str, np.ndarray]:
    """Per-position :class:`YawBest` arrays (H, W, K) where nothing scores."""
    out = {}
    for name in _BEST_FIELDS:
        real = name in ("factor", "score")
        out[name] = np.full((*shape, n_yaw), 0 if real else -1, dtype=np.float64 if real else np.int64)
    return out


def _same_float(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


def _rows_of(vmap: VoxelMap, ijk: np.ndarray) -> np.ndarray:
    """Row of each cell of ``ijk`` in ``vmap`` (-1: absent)."""
    keys = cell_keys(vmap.ijk)
    q = cell_keys(ijk)
    pos = np.minimum(np.searchsorted(keys, q), max(len(keys) - 1, 0))
    found = (keys[pos] == q) if len(keys) else np.zeros(len(q), dtype=bool)
    return np.where(found, pos, -1)


def _boundary(vmap: VoxelMap, rows: np.ndarray) -> np.ndarray:
    """Room-boundary cells of ``extract_walls`` (ceiling; floor at floor height): never obstacles."""
    sem = vmap.semantic[rows]
    out = sem == NYU40_CEILING
    if np.isfinite(vmap.floor_z):
        out |= (sem == NYU40_FLOOR) & (np.abs(vmap.mean[rows, 2] - vmap.floor_z) <= float(vmap.voxel_size))
    return out


def _obstacle_changes(old: VoxelMap, new: VoxelMap, touched: np.ndarray, old_rows, new_rows) -> np.ndarray:
    """(n, 3) the touched voxels that are an obstacle box (present, not boundary) before xor after."""
    was = old_rows >= 0
    was[was] = ~_boundary(old, old_rows[was])
    now = new_rows >= 0
    now[now] = ~_boundary(new, new_rows[now])
    return touched[was != now]


def _other_cells(vmap: VoxelMap, walls: WallSet) -> np.ndarray:
    """B_other of ``vmap`` for unchanged walls, by the rule of ``extract_walls`` (not thick, not boundary)."""
    thick = [np.asarray(w.thick_ijk).reshape(-1, 3) for w in walls.walls]
    in_thick = np.isin(cell_keys(vmap.ijk), cell_keys(np.concatenate(thick + [np.zeros((0, 3), np.int32)])))
    other = ~in_thick & ~_boundary(vmap, np.arange(len(vmap)))
    return sorted_ijk(vmap.ijk[other])


_WALL_ARRAYS = ("p0", "p1", "normal", "thin_ijk", "thick_ijk")


def _wall_key(w) -> tuple:
    """Everything the scorer reads of one wall, hashable (two walls with the same key score alike)."""
    arrays = tuple((np.asarray(getattr(w, f)).dtype.str, np.asarray(getattr(w, f)).shape,
                    np.asarray(getattr(w, f)).tobytes()) for f in _WALL_ARRAYS)  # fmt: skip
    return (*arrays, w.z_min, w.z_max, w.rms_m, w.inliers)


def _match_walls(old: WallSet, new: WallSet) -> np.ndarray:
    """(N_new,) the id of the identical old wall of each new wall (-1: a new or changed wall).

    Walls are matched by content (cells, geometry, fit), not by index, so a wall that only moved in the
    order keeps its results; equal walls are paired in order.
    """
    free: dict[tuple, list[int]] = {}
    for i, w in enumerate(old.walls):
        free.setdefault(_wall_key(w), []).append(i)
    out = np.full(len(new.walls), -1, dtype=np.int64)
    for i, w in enumerate(new.walls):
        ids = free.get(_wall_key(w))
        if ids:
            out[i] = ids.pop(0)
    return out


def _scene_reach(scorer: PoseScorer) -> float:
    """The ``reach_m`` a PoseScorer passes to ``build_obstacle_scene``."""
    if scorer.autofocus:
        return math.inf
    return float(scorer.cell_reach_m.max()) if scorer.cell_reach_m.size else 0.0


def _scene_wide_change(old: PoseScorer, new: PoseScorer, old_of_new: np.ndarray) -> str:
    """Why every pose must be scored again ('' when the per-wall rescoring holds).

    The kept walls must keep their relative order: equal scores go to the lower wall id, so a kept
    position's result stays that of a recompute only when the unchanged walls compare alike.
    """
    kept = old_of_new[old_of_new >= 0]
    if np.any(np.diff(kept) < 0):
        return f"wall order changed ({len(old.walls.walls)} -> {len(new.walls.walls)} walls)"
    if old.optical_z != new.optical_z:
        return "floor height changed"
    if len(old.sizes) != len(new.sizes) or any(
        not np.array_equal(a, b) for a, b in zip(old.sizes, new.sizes)
    ):
        return "image size table changed"
    return ""
