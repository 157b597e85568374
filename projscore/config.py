"""Typed, frozen configuration: one dataclass per stage, loaded from YAML.

Precedence: the dataclass defaults < a ``--config`` YAML file < command-line
flags (given as dotted overrides such as ``{"score.step_m": 0.2}``).  Unknown
keys are rejected with their dotted name.  The resolved config, every key, is
written into every run folder together with its hash (:func:`config_hash`, of
every key, versioned by :data:`HASH_VERSION`), so that every artifact can be
traced to the settings that made it; ``configs/default.yaml`` is generated from
these dataclasses (:mod:`projscore.config_file`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import types
import typing
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import yaml

from .errors import ConfigError


def _require(ok: bool, key: str, rule: str, value: Any) -> None:
    if not ok:
        raise ConfigError(f"config key '{key}' must be {rule}, got {value!r}")


HASH_VERSION = 2
"""Version of :func:`config_hash`: 2 hashes every key of the resolved config.  Version 1 left a switch
(a field marked :data:`_V1_OMITTED_AT_DEFAULT`) out while it had its default value, so that changing such a
default left old artifacts looking fresh; the run manifest records the version with each hash, and an entry
of another version is stale."""

_V1_OMITTED_AT_DEFAULT = {"v1": "omitted_at_default"}
"""Field metadata: a switch added after the first artifacts were written, which the version-1 form of
the hash (:func:`provenance_hash`, the tag inside artifacts) leaves out while it has its default value."""


def _switch(default: Any, **kwargs: Any) -> Any:
    """A dataclass field the provenance tag leaves out while at ``default`` (see ``_V1_OMITTED_AT_DEFAULT``)."""
    if dataclasses.is_dataclass(default) or callable(default):
        return field(default_factory=default, metadata=_V1_OMITTED_AT_DEFAULT, **kwargs)
    return field(default=default, metadata=_V1_OMITTED_AT_DEFAULT, **kwargs)


def _positive(section: str, obj: Any, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        _require(v > 0, f"{section}.{name}", "> 0", v)


@dataclass(frozen=True)
class NdtConfig:
    """Building the NDT voxel map from labelled points."""

    voxel_size_m: float = 0.1
    """Edge length of an NDT cell, metres."""
    floor_label: int = 2
    """NYU40 id of the floor class (used for the floor height)."""
    floor_percentile: float = 5.0
    """Floor height = this percentile of the z of floor-labelled cell means (low: warped or noisy floors)."""
    min_points_per_cell: int = 1
    """Cells with fewer points are dropped."""

    def __post_init__(self) -> None:
        _positive("ndt", self, "voxel_size_m")
        _require(
            0 <= self.floor_percentile <= 100, "ndt.floor_percentile", "in [0, 100]", self.floor_percentile
        )


@dataclass(frozen=True)
class WallsConfig:
    """Wall extraction, Algorithm 1 of the paper."""

    surface_labels: tuple[int, ...] = (1,)
    """NYU40 ids whose cells are projection-surface candidates (default: wall)."""
    alpha_m: float = 0.0
    """RANSAC thick-inlier threshold alpha, metres; 0 = take it from alpha_by_dataset_m."""
    alpha_by_dataset_m: dict[str, float] = field(
        default_factory=lambda: {"hypersim": 0.1, "scannet": 0.3, "morphia": 0.3, "default": 0.3}
    )
    """alpha per dataset profile (paper Table 1), metres; ``default`` for the rest."""
    min_wall_height_gap_m: float = 0.5
    """A column of wall lower than this splits the segment (gap detection), metres."""
    min_wall_size_cells: int = 20
    """Stop when the thin inlier set has fewer cells than this."""
    ransac_iterations: int = 1000
    """RANSAC hypotheses per wall."""
    max_walls: int = 100
    """Safety bound on the number of walls per scene."""
    semantics: bool = _switch(True)
    """False (ablation ``no-semantics``): every occupied cell but floor and ceiling is a wall candidate,
    so every vertical planar structure (pictures, doors, TVs, windows, cabinet fronts) can become a wall."""
    thin_refit: bool = _switch(True)
    """False (ablation ``no-thin-set``): Algorithm 1 without the B_thin refit: the wall line is the thick
    RANSAC line and the surface cells are the whole thick set."""
    surface_classes: tuple[str, ...] = _switch(("wall",))
    """Kinds of surface an image may be projected on (:data:`projscore.types.SURFACE_CLASS_LABELS`): ``wall``
    (the cells of ``surface_labels``), ``door`` and the large vertical faces of furniture (``cabinet``,
    ``bookshelf``, ``dresser``, ``refrigerator``, ``otherfurniture``).  Each kind other than ``wall`` is
    found after the walls, by the same RANSAC and gap rules on its own cells, with its own minimum size
    (``class_min_area_m2``).  Pictures, TVs, mirrors, windows and whiteboards cannot be named."""
    class_min_area_m2: dict[str, float] = _switch(
        lambda: {
            "door": 1.0,
            "cabinet": 0.6,
            "bookshelf": 0.6,
            "dresser": 0.5,
            "refrigerator": 0.8,
            "otherfurniture": 0.8,
        }  # fmt: skip
    )
    """Smallest thin face, m^2, of a segment of each surface kind other than ``wall`` (which keeps
    ``min_wall_size_cells``); a kind not listed uses ``min_wall_size_cells``."""
    store_colours: bool = _switch(False)
    """True: each wall keeps the mean colour of its thin cells (``walls.npz``), which the appearance
    factor of the score (``score.appearance``) reads."""

    def __post_init__(self) -> None:
        from .types import SURFACE_CLASS_LABELS, UNSUITABLE_CLASSES

        # Settings that can only give no wall, and so zero scores everywhere, are refused.
        _positive("walls", self, "ransac_iterations", "max_walls", "min_wall_size_cells")

        for name in self.surface_classes:
            if name in UNSUITABLE_CLASSES:
                raise ConfigError(
                    f"config key 'walls.surface_classes': {name!r} is not a projection surface "
                    f"(excluded: {', '.join(UNSUITABLE_CLASSES)})"
                )
            _require(
                name in SURFACE_CLASS_LABELS,
                "walls.surface_classes",
                f"names from {', '.join(SURFACE_CLASS_LABELS)}",
                name,
            )
        _require(
            "wall" in self.surface_classes,
            "walls.surface_classes",
            "a list that holds 'wall'",
            self.surface_classes,
        )
        for name, area in self.class_min_area_m2.items():
            _require(area > 0, f"walls.class_min_area_m2.{name}", "> 0", area)

    def min_cells_for(self, surface_class: str, voxel_size_m: float) -> int:
        """Smallest thin set, in cells of ``voxel_size_m``, of a segment of ``surface_class``."""
        if surface_class == "wall" or surface_class not in self.class_min_area_m2:
            return int(self.min_wall_size_cells)
        return max(1, int(math.ceil(self.class_min_area_m2[surface_class] / voxel_size_m**2 - 1e-9)))

    def alpha_for(self, dataset: str) -> float:
        """alpha in metres for a dataset profile name."""
        if self.alpha_m > 0:
            return self.alpha_m
        table = self.alpha_by_dataset_m
        return float(table.get(dataset, table.get("default", 0.3)))


@dataclass(frozen=True)
class ReachConfig:
    """Occupancy grid and reachability (paper 4.1)."""

    resolution_m: float = 0.1
    """2D grid cell size, metres."""
    slice_min_m: float = 0.1
    """Lower bound of the obstacle slice above the floor, metres."""
    slice_max_m: float = 1.5
    """Upper bound of the obstacle slice above the floor, metres."""
    robot_radius_m: float = 0.25
    """Obstacles are inflated by this radius, metres."""
    floor_fill_cells: int = 1
    """Morphological closing of the observed floor (iterations of a 3x3 element): fills unknown holes up to
    about twice this many cells wide that sparse scans leave in the floor; 0 = off."""
    start_in_largest_region: bool = True
    """Start at the cell nearest the floor centroid within the largest connected traversable region
    (False: nearest over all traversable cells, the paper's literal rule, which can pick a closed pocket)."""

    def __post_init__(self) -> None:
        _positive("reach", self, "resolution_m")
        _require(self.robot_radius_m >= 0, "reach.robot_radius_m", ">= 0", self.robot_radius_m)
        _require(
            self.slice_min_m < self.slice_max_m, "reach.slice_min_m", "< reach.slice_max_m", self.slice_min_m
        )


@dataclass(frozen=True)
class ProjectorConfig:
    """Projector intrinsics, pan-tilt unit and mount (a small portable projector)."""

    width_px: int = 1920
    """Projector image width, pixels."""
    height_px: int = 1080
    """Projector image height, pixels."""
    throw_ratio: float = 1.2
    """Throw distance / image width; fx = throw_ratio * width_px (horizontal FOV ~45 deg)."""
    lens_offset: float = 0.0
    """Vertical lens offset as a fraction of half the image height (0 = centred, 1 = image above axis)."""
    height_m: float = 1.2
    """Height of the optical centre above the floor, metres (paper Table 1)."""
    tilt_min_deg: float = -20.0
    """Lowest PTU tilt (negative = down), degrees."""
    tilt_max_deg: float = 60.0
    """Highest PTU tilt, degrees."""
    pan_min_deg: float = -180.0
    """PTU pan limit relative to the robot heading, degrees (-180..180 = free)."""
    pan_max_deg: float = 180.0
    """PTU pan limit relative to the robot heading, degrees."""
    optical_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Optical centre relative to the tilt axis in the tilted frame (forward, left, up), metres."""

    @property
    def fx_px(self) -> float:
        return self.throw_ratio * self.width_px

    @property
    def hfov_rad(self) -> float:
        """Full horizontal field of view, radians."""
        return 2.0 * math.atan(0.5 / self.throw_ratio)

    @property
    def vfov_rad(self) -> float:
        """Full vertical field of view (without lens offset), radians."""
        return 2.0 * math.atan(0.5 * self.height_px / self.fx_px)

    @property
    def vfov_bounds_rad(self) -> tuple[float, float]:
        """(lower, upper) elevation of the image edges relative to the optical axis, radians."""
        half = 0.5 * self.height_px / self.fx_px
        off = self.lens_offset * half
        return (math.atan(-half + off), math.atan(half + off))

    def __post_init__(self) -> None:
        _positive("projector", self, "width_px", "height_px", "throw_ratio", "height_m")
        _require(
            self.tilt_min_deg <= self.tilt_max_deg,
            "projector.tilt_min_deg",
            "<= tilt_max_deg",
            self.tilt_min_deg,
        )
        _require(
            self.pan_min_deg <= self.pan_max_deg, "projector.pan_min_deg", "<= pan_max_deg", self.pan_min_deg
        )


@dataclass(frozen=True)
class ScoreConfig:
    """The pose score (paper 3.1.3) and the brute-force grid."""

    step_m: float = 0.2
    """Grid step between positions, metres."""
    angles: int = 36
    """Number of uniformly spaced yaws."""
    d_opt_m: float = 3.0
    """Optimal (focus) distance to the surface, metres."""
    d_tol_m: float = 5.0
    """Allowed deviation from d_opt, metres."""
    aspect_w: int = 16
    """Image aspect ratio, width part."""
    aspect_h: int = 9
    """Image aspect ratio, height part."""
    autofocus: bool = False
    """True: the distance factor is 1 (a projector with auto-focus)."""
    raycast_threads: int = 0
    """Threads per Open3D ray-casting call (0 = OMP_NUM_THREADS if set, else all cores; results never depend on it)."""
    occlusion: bool = _switch(True)
    """False (ablation ``no-occlusion``): no visibility test; every wall cell in the field of view is usable."""
    angle_term: bool = _switch(True)
    """False (ablation ``no-angle``): the incidence factor ``|sin(wall_angle - pose_angle)|`` is 1."""
    appearance: bool = _switch(False)
    """True: the appearance factor of :mod:`projscore.appearance` (on walls with colours,
    ``walls.store_colours``): cells darker than ``luminance_floor`` or more textured than
    ``texture_ceiling`` cannot hold the image, and the score is scaled by the image's mean suitability.
    A wall without colours (a scan without them) is not judged: it scores as in the paper."""
    luminance_floor: float = _switch(0.35)
    """Lowest relative luminance (cell luminance / the scene's brightest wall colour) of a usable cell.
    Physical reading in :mod:`projscore.appearance`: ``pi * A * L_min / (N * r_ref)``."""
    texture_ceiling: float = _switch(0.12)
    """Highest texture (standard deviation of relative luminance over the cell and its neighbours) of a
    usable cell: the Weber contrast of a pattern that still leaves the image readable."""
    colour_weight: float = _switch(0.5)
    """Weight of the colour term in the suitability (``1 - colour_weight * saturation``; 0 = ignore colour)."""
    eye_height_m: float = _switch(0.0)
    """Viewing height above the floor, metres (seated about 1.2, standing about 1.6); 0 = no preference.
    The factor is ``1 - min(1, max(0, |z_c - eye| - eye_tolerance_m) / eye_falloff_m)`` of the image
    centre height ``z_c``."""
    eye_tolerance_m: float = _switch(0.3)
    """Image centres within this of the eye height keep their score, metres."""
    eye_falloff_m: float = _switch(1.5)
    """Beyond the tolerance the factor falls linearly to 0 over this many metres."""

    def __post_init__(self) -> None:
        _positive("score", self, "step_m", "angles", "d_tol_m", "aspect_w", "aspect_h")
        _positive("score", self, "eye_falloff_m")
        _require(self.eye_height_m >= 0, "score.eye_height_m", ">= 0", self.eye_height_m)
        _require(self.eye_tolerance_m >= 0, "score.eye_tolerance_m", ">= 0", self.eye_tolerance_m)
        _require(0 <= self.luminance_floor <= 1, "score.luminance_floor", "in [0, 1]", self.luminance_floor)
        _require(self.texture_ceiling > 0, "score.texture_ceiling", "> 0", self.texture_ceiling)
        _require(0 <= self.colour_weight <= 1, "score.colour_weight", "in [0, 1]", self.colour_weight)


@dataclass(frozen=True)
class QueryConfig:
    """Best pose near a point: grid lookup or particle swarm optimisation."""

    method: str = "grid"
    """``grid`` (precomputed scores) or ``pso`` (live score evaluations)."""
    radius_m: float = 2.0
    """Search radius around the query point, metres."""
    pso_particles: int = 40
    """PSO swarm size."""
    pso_iterations: int = 25
    """PSO iterations (evaluations <= particles * iterations)."""
    user_fov_deg: float = 90.0
    """Robot camera field of view used by ``--user``, degrees."""
    user_max_distance_m: float = 5.0
    """With ``--user``: the user must be at most this far from the robot, metres."""
    user_min_distance_m: float = 0.5
    """With ``--user``: the robot keeps at least this distance from the user, metres."""

    def __post_init__(self) -> None:
        _require(self.method in ("grid", "pso"), "query.method", "grid or pso", self.method)
        _positive("query", self, "radius_m", "pso_particles", "pso_iterations")


@dataclass(frozen=True)
class StudyConfig:
    """The paper's studies (section 4)."""

    radius_min_m: float = 0.2
    """Smallest search radius of Figure 3a/3b, metres."""
    radius_max_m: float = 10.0
    """Largest search radius, metres."""
    radius_step_m: float = 0.2
    """Step between search radii, metres."""
    samples_per_radius: int = 100
    """Random reachable start poses per radius."""
    success_diagonal_m: float = 0.76708
    """Success when the surface diagonal is at least 2 x 15.1 inches, metres."""
    pr_obstructed_fraction: float = 0.15
    """A surface is a false positive above this obstructed fraction."""
    pr_merge_iou: float = 0.5
    """Rectangles on one wall with IoU above this merge into one surface."""
    pr_min_diagonal_m: float = 0.76708
    """A missed free region needs room for this diagonal to be a false negative, metres."""

    def __post_init__(self) -> None:
        _positive("study", self, "radius_min_m", "radius_step_m", "samples_per_radius")
        _require(
            self.radius_min_m <= self.radius_max_m, "study.radius_min_m", "<= radius_max_m", self.radius_min_m
        )


@dataclass(frozen=True)
class SynthConfig:
    """The synthetic home generator."""

    image_width_px: int = 256
    """Rendered image width for the hypersim profile, pixels."""
    image_height_px: int = 192
    """Rendered image height, pixels."""
    frames_per_camera: int = 80
    """Frames per camera trajectory (hypersim profile)."""
    meters_per_asset_unit: float = 0.0254
    """Hypersim profile: metres per asset unit written to metadata_scene.csv (not 1, so units are exercised)."""
    scannet_max_edge_m: float = 0.1
    """ScanNet profile: the mesh is tessellated to this edge length before noise and holes, metres."""
    morphia_points_per_m2: float = 400.0
    """MORPHIA profile: points sampled per square metre of surface."""
    scan_noise_base_m: float = 0.005
    """Scan profiles: depth noise standard deviation at the scanner, metres."""
    scan_noise_per_m: float = 0.008
    """ScanNet profile: growth of the depth noise standard deviation per metre of range."""
    scan_noise_scale: float = 1.0
    """Multiplies all scan depth noise (0 = exact surfaces)."""
    scan_defects: bool = True
    """Scan profiles: cut holes, wall tops, ceiling, and flip labels at object borders."""
    label_error_fraction: float = 0.03
    """Scan profiles: at most this fraction of points/vertices get a neighbouring object's label."""
    paint_walls: bool = _switch(True)
    """Scan profiles: every wall face gets a finish (light or dark paint, a strong colour, wallpaper,
    tiles; :mod:`projscore.synth.paint`) in the scan's colours, and the ground truth records where it is
    suitable.  Drawn from a random stream of its own: the geometry is the same as without it."""
    object_surfaces: bool = _switch(True)
    """The ground truth also lists the flat fronts of closed doors and box furniture (wardrobes,
    cabinets, dressers, refrigerators) with their free regions (``surfaces`` in ground_truth.json)."""


@dataclass(frozen=True)
class Map2dConfig:
    """The ``2d-map`` method: what a robot with a 2D laser occupancy map knows (Stricker et al. 2015)."""

    laser_height_m: float = 0.3
    """Height of the laser scan plane above the floor, metres: the map is the layer of cells it cuts."""
    nominal_height_m: float = 2.5
    """Every wall is assumed free and flat from the floor to this height, metres."""
    min_wall_cells: int = 8
    """Stop fitting lines when a line has fewer occupied map cells than this."""
    obstacle_depth_m: float = 0.6
    """An occupied cell of the slice at most this far in front of a wall blocks its columns behind it, metres."""

    def __post_init__(self) -> None:
        _positive("map2d", self, "laser_height_m", "nominal_height_m", "min_wall_cells")
        _require(self.obstacle_depth_m >= 0, "map2d.obstacle_depth_m", ">= 0", self.obstacle_depth_m)


@dataclass(frozen=True)
class WholeWallsConfig:
    """The ``whole-walls`` method's wall model (:mod:`projscore.wall_model`): one wall per physical wall, from
    the map's wall instances, merged across explained gaps."""

    plane_distance_m: float = 0.1
    """A cell is an inlier of a plane of its group when its mean lies this close to it, metres (capped at
    alpha); the plane is chosen and refitted on the cells within half of it."""
    max_hypotheses: int = 256
    """At most this many cells' own planes are tried per plane of a group."""
    normal_angle_deg: float = 30.0
    """A cell whose NDT normal is further than this from a plane's is no inlier of it, degrees."""
    split_gap_m: float = 0.35
    """A plane's cells split into pieces where consecutive cells along it are further apart, metres."""
    min_piece_cells: int = 6
    """Fewest cells of a piece and of a wall's line."""
    min_length_m: float = 0.25
    """Shortest piece and wall kept, metres."""
    min_surface_cells: int = 20
    """Fewest surface (thin) cells of a wall; a smaller one's cells stay obstacles (B_other)."""
    merge_angle_deg: float = 8.0
    """Pieces this close in direction may be one wall, degrees."""
    merge_offset_m: float = 0.12
    """Each piece's middle must lie this close to the other's line for them to be one wall, metres."""
    max_bridge_m: float = 3.0
    """Longest gap bridged between two pieces of one wall, metres."""
    passage_depth_m: float = 0.4
    """Floor this far beyond the wall line inside a gap makes it a passage (kept), metres."""
    front_depth_m: float = 0.6
    """Non-wall cells up to this far in front of a bridged gap name it ``furniture``, metres."""
    thin_distance_m: float = 0.1
    """A wall's surface (thin) cells lie this close to its line or to their own piece's plane, metres;
    non-wall cells this far and half a cell behind its line are fixtures in it (doors, windows, pictures)."""
    hidden_depth_m: float = 0.65
    """Wall cells with an obstacle cell this close in front or a fixture in the wall's band are no surface,
    metres: furniture up to 0.6 m before a wall (a chair back, a bed's edge, a shelf) stands between the
    image and anyone looking at it, and a cell's mean lies up to half a cell inside the object's face."""
    max_tilt_deg: float = 10.0
    """A wall's 3D plane (of its surface cells' means) leans at most this far from vertical, degrees."""

    def __post_init__(self) -> None:
        _positive(
            "whole_walls",
            self,
            "plane_distance_m",
            "max_hypotheses",
            "normal_angle_deg",
            "split_gap_m",
            "min_piece_cells",
            "min_length_m",
            "min_surface_cells",
            "merge_angle_deg",
            "merge_offset_m",
            "thin_distance_m",
        )
        for name in ("max_bridge_m", "passage_depth_m", "front_depth_m", "hidden_depth_m"):
            _require(getattr(self, name) >= 0, f"whole_walls.{name}", ">= 0", getattr(self, name))
        for name in ("normal_angle_deg", "merge_angle_deg", "max_tilt_deg"):
            v = getattr(self, name)
            _require(0 <= v <= 90, f"whole_walls.{name}", "in [0, 90]", v)


@dataclass(frozen=True)
class BatchConfig:
    """Running stages over scenes."""

    workers: int = 1
    """1 = serial in this process; N > 1 = a local Dask cluster of N processes."""
    scheduler: str = ""
    """Address of an existing Dask scheduler (overrides workers)."""
    chunk_rows: int = 0
    """Split a scene's scoring into chunks of this many grid rows (0 = whole scene)."""

    def __post_init__(self) -> None:
        _require(self.workers >= 1, "batch.workers", ">= 1", self.workers)
        _require(self.chunk_rows >= 0, "batch.chunk_rows", ">= 0", self.chunk_rows)


@dataclass(frozen=True)
class Config:
    """The whole resolved configuration of a run."""

    seed: int = 0
    """Seed of every random choice (RANSAC, sampling, PSO, synthetic scenes)."""
    ndt: NdtConfig = field(default_factory=NdtConfig)
    walls: WallsConfig = field(default_factory=WallsConfig)
    reach: ReachConfig = field(default_factory=ReachConfig)
    projector: ProjectorConfig = field(default_factory=ProjectorConfig)
    score: ScoreConfig = field(default_factory=ScoreConfig)
    query: QueryConfig = field(default_factory=QueryConfig)
    study: StudyConfig = field(default_factory=StudyConfig)
    synth: SynthConfig = field(default_factory=SynthConfig)
    batch: BatchConfig = field(default_factory=BatchConfig)
    method: str = _switch("paper")
    """The scoring method (:data:`projscore.methods.METHODS`): ``paper`` or a baseline or ablation."""
    methods: tuple[str, ...] = _switch(())
    """The scoring methods ``make reproduce`` scores and compares side by side (``paper`` always);
    empty: every method of :data:`projscore.methods.METHODS`."""
    map2d: Map2dConfig = _switch(Map2dConfig)
    whole_walls: WholeWallsConfig = _switch(WholeWallsConfig)

    def __post_init__(self) -> None:
        _require(
            isinstance(self.seed, int) and 0 <= self.seed < 2**63,
            "seed",
            "an integer in [0, 2^63)",
            self.seed,
        )


# ---------------------------------------------------------------- conversion


def _at_default(obj: Any, f: dataclasses.Field) -> bool:
    if f.default is not dataclasses.MISSING:
        default = f.default
    elif f.default_factory is not dataclasses.MISSING:
        default = f.default_factory()
    else:
        return False
    return getattr(obj, f.name) == default


def _plain(value: Any, v1: bool) -> Any:
    """JSON/YAML-ready form of a config value (tuples become lists, mappings sorted by key).

    ``v1``: leave out the switches at their default (the version-1 form, :func:`provenance_hash`).
    """
    if dataclasses.is_dataclass(value):
        return {
            f.name: _plain(getattr(value, f.name), v1)
            for f in fields(value)
            if not (v1 and f.metadata.get("v1") == "omitted_at_default" and _at_default(value, f))
        }
    if isinstance(value, (tuple, list)):
        return [_plain(x, v1) for x in value]
    if isinstance(value, dict):
        return {str(k): _plain(x, v1) for k, x in sorted(value.items())}
    return value


def to_dict(cfg: Any) -> dict[str, Any]:
    """Plain, JSON/YAML-ready dict of a config dataclass, every key (tuples become lists)."""
    return _plain(cfg, v1=False)


def _coerce(value: Any, hint: Any, key: str) -> Any:
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    try:
        if hint is bool:
            if not isinstance(value, bool):
                raise TypeError
            return value
        if hint is int:
            if isinstance(value, bool) or (isinstance(value, float) and not value.is_integer()):
                raise TypeError
            return int(value)
        if hint is float:
            if isinstance(value, bool):
                raise TypeError
            out = float(value)
            if not math.isfinite(out):
                raise TypeError
            return out
        if hint is str:
            if not isinstance(value, str):
                raise TypeError
            return value
        if origin is tuple:
            if not isinstance(value, (list, tuple)):
                raise TypeError
            inner = args[0] if args else Any
            if len(args) == 2 and args[1] is Ellipsis:
                return tuple(_coerce(v, inner, key) for v in value)
            if len(args) != len(value):
                raise TypeError
            return tuple(_coerce(v, a, key) for v, a in zip(value, args))
        if origin is dict:
            if not isinstance(value, dict):
                raise TypeError
            return {str(k): _coerce(v, args[1], f"{key}.{k}") for k, v in value.items()}
        if origin in (typing.Union, types.UnionType):
            return value
    except (TypeError, ValueError):
        raise ConfigError(
            f"config key '{key}': expected {getattr(hint, '__name__', hint)}, got {value!r}"
        ) from None
    return value


def _build(cls: type, data: dict[str, Any], prefix: str) -> Any:
    hints = typing.get_type_hints(cls)
    names = {f.name for f in fields(cls)}
    for key in data:
        if key not in names:
            raise ConfigError(f"unknown config key '{prefix}{key}'")
    kwargs: dict[str, Any] = {}
    for f in fields(cls):
        if f.name not in data:
            continue
        hint = hints[f.name]
        value = data[f.name]
        if dataclasses.is_dataclass(hint):
            if not isinstance(value, dict):
                raise ConfigError(f"config key '{prefix}{f.name}' must be a mapping")
            kwargs[f.name] = _build(hint, value, f"{prefix}{f.name}.")
        else:
            kwargs[f.name] = _coerce(value, hint, prefix + f.name)
    return cls(**kwargs)


def _deep_merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = v
    return out


def _dotted_to_nested(overrides: dict[str, Any]) -> dict[str, Any]:
    nested: dict[str, Any] = {}
    for dotted, value in overrides.items():
        parts = dotted.split(".")
        node = nested
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = value
    return nested


def load_config(path: str | Path | None = None, overrides: dict[str, Any] | None = None) -> Config:
    """Resolve defaults < YAML file at ``path`` < dotted ``overrides``.

    ``None`` values in ``overrides`` are ignored (a flag the user did not give).
    """
    data: dict[str, Any] = {}
    if path is not None:
        p = Path(path)
        try:
            loaded = yaml.safe_load(p.read_text())
        except FileNotFoundError:
            raise ConfigError(f"{p}: config file not found") from None
        except yaml.YAMLError as err:
            raise ConfigError(f"{p}: not valid YAML ({str(err).splitlines()[0]})") from None
        if loaded is None:
            loaded = {}
        if not isinstance(loaded, dict):
            raise ConfigError(f"{p}: a config file must be a mapping at the top level")
        data = loaded
    if overrides:
        given = {k: v for k, v in overrides.items() if v is not None}
        data = _deep_merge(data, _dotted_to_nested(given))
    try:
        return _build(Config, data, "")
    except ConfigError as err:
        if path is not None and not str(err).startswith(str(path)):
            raise ConfigError(f"{path}: {err}") from None
        raise


def dump_config(cfg: Config) -> str:
    """The resolved config as YAML text: every key, in the dataclasses' order."""
    return yaml.safe_dump(to_dict(cfg), sort_keys=False, default_flow_style=None)


def _digest(doc: Any) -> str:
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def config_hash(cfg: Any) -> str:
    """16 hex digits identifying a config, a section of it, or a mapping of sections: every key, under
    :data:`HASH_VERSION` (so that a hash of another version never equals it)."""
    return _digest({"hash_version": HASH_VERSION, "config": _plain(cfg, v1=False)})


def provenance_hash(cfg: Any) -> str:
    """The version-1 hash of a config (switches at their default left out): the ``config_hash`` tag that
    ``walls.json``, ``walls.npz``, ``reach.npz``, ``scores.npz`` and ``timing.json`` carry.

    Provenance only, never freshness (that is the manifest's :func:`config_hash`); it keeps its first
    form so that an artifact's bytes depend on the computation alone, not on the hash version.
    """
    return _digest(_plain(cfg, v1=True))
