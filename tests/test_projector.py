"""Projector model and warp: frames, limits, and a ray-cast simulation that proves the warp.

The simulation builds the projector pose itself from pan, tilt and the mount
(independently of ``projector_to_map``), casts the ray of every projector pixel
onto the wall plane, and measures where the warped content lands.
"""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np
import pytest

from projscore.config import ProjectorConfig
from projscore.errors import ProjscoreError
from projscore.projector import (
    UnreachableProjection,
    base_to_map,
    intrinsics,
    plan_projection,
    project_points,
    projector_to_map,
    robot_message,
    test_pattern,
    warp_content,
)

CFG = ProjectorConfig()


def wall_rectangle(centre: np.ndarray, normal_xy: np.ndarray, width_m: float) -> np.ndarray:
    """(4, 3) BL, BR, TR, TL of a 16:9 rectangle on a vertical wall whose normal points into the room."""
    n = np.array([normal_xy[0], normal_xy[1], 0.0]) / np.linalg.norm(normal_xy)
    # A viewer in the room looks along -n; with +z up their right is (-n) x z.
    right = np.cross(-n, np.array([0.0, 0.0, 1.0]))
    up = np.array([0.0, 0.0, 1.0])
    half_w, half_h = width_m / 2, width_m * 9 / 16 / 2
    c = np.asarray(centre, dtype=np.float64)
    return np.array(
        [c - half_w * right - half_h * up, c + half_w * right - half_h * up, c + half_w * right + half_h * up]
        + [c - half_w * right + half_h * up]
    )


def independent_pose(plan, cfg: ProjectorConfig, floor_z: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Optical centre (3,) and camera-to-map rotation (3, 3) rebuilt from pan, tilt and the mount."""
    x, y, heading = plan.robot_pose
    psi, tau = heading + plan.pan_rad, plan.tilt_rad
    fwd = np.array([math.cos(psi) * math.cos(tau), math.sin(psi) * math.cos(tau), math.sin(tau)])
    left = np.array([-math.sin(psi), math.cos(psi), 0.0])
    up = np.cross(fwd, left)
    off = cfg.optical_offset_m
    centre = np.array([x, y, floor_z + cfg.height_m]) + off[0] * fwd + off[1] * left + off[2] * up
    rotation = np.column_stack([-left, -up, fwd])  # camera x right, y down, z forward
    return centre, rotation


def independent_k(cfg: ProjectorConfig) -> np.ndarray:
    f = cfg.throw_ratio * cfg.width_px
    cx = cfg.width_px / 2 - 0.5  # width/2 from the left image edge, integer pixel centres
    cy = cfg.height_px / 2 * (1 + cfg.lens_offset) - 0.5
    return np.array([[f, 0, cx], [0, f, cy], [0, 0, 1.0]])


def cast_to_wall(pixels: np.ndarray, plan, cfg: ProjectorConfig) -> np.ndarray:
    """(N, 2) wall coordinates (s along BL->BR, t along BL->TL, metres) of projector pixels (N, 2)."""
    centre, rotation = independent_pose(plan, cfg)
    k_inv = np.linalg.inv(independent_k(cfg))
    dirs = np.column_stack([pixels, np.ones(len(pixels))]) @ k_inv.T @ rotation.T
    bl, br, _, tl = plan.rect_corners_m
    u = (br - bl) / np.linalg.norm(br - bl)
    v = (tl - bl) / np.linalg.norm(tl - bl)
    n = np.cross(u, v)
    t = ((bl - centre) @ n) / (dirs @ n)
    assert np.all(t > 0)
    pts = centre + t[:, None] * dirs - bl
    return np.column_stack([pts @ u, pts @ v])


def square_id_image(width: int, height: int, side: int) -> np.ndarray:
    """float32 content where every square of ``side`` pixels holds 1 + its index (row-major)."""
    jj, ii = np.meshgrid(np.arange(width), np.arange(height))
    cols = width // side
    return (1 + (ii // side) * cols + jj // side).astype(np.float32)


def simulate(plan, cfg: ProjectorConfig, side_px: int) -> dict:
    """Cast every projector pixel onto the wall; what content does it show there?

    The warp is applied (as for ``warped.png``) to three content images: the
    content column and row of every content pixel (linear ramps, so bilinear
    interpolation reproduces them exactly) and a square-id checkerboard
    (nearest neighbour).  Every lit projector pixel's ray is cast onto the wall.
    """
    cw, ch = plan.content_size_px
    jj, ii = np.meshgrid(np.arange(cw, dtype=np.float32), np.arange(ch, dtype=np.float32))
    col = warp_content(jj, plan)
    row = warp_content(ii, plan)
    ids = warp_content(square_id_image(cw, ch, side_px), plan, interpolation=cv2.INTER_NEAREST)
    lit_any = warp_content(np.ones((ch, cw), np.float32), plan) > 0
    w, h = cfg.width_px, cfg.height_px
    # Wall coordinates of all pixel corners, so that each pixel's footprint is a known quad.
    gu, gv = np.meshgrid(np.arange(w + 1) - 0.5, np.arange(h + 1) - 0.5)
    st = cast_to_wall(np.column_stack([gu.ravel(), gv.ravel()]), plan, cfg).reshape(h + 1, w + 1, 2)
    a, b, c, d = st[:-1, :-1], st[:-1, 1:], st[1:, 1:], st[1:, :-1]
    diag1, diag2 = c - a, d - b
    area = 0.5 * np.abs(diag1[..., 0] * diag2[..., 1] - diag1[..., 1] * diag2[..., 0])
    centre = cast_to_wall(
        np.column_stack([g.ravel() for g in np.meshgrid(np.arange(w), np.arange(h))]), plan, cfg
    )
    centre = centre.reshape(h, w, 2)
    # Fully interior pixels: all bilinear taps inside the content (edge pixels blend with black).
    full = warp_content(np.ones((ch, cw), np.float32), plan) > 0.999
    lit = ids > 0
    sq = ids[lit].astype(np.int64)
    wts, pos = area[lit], centre[lit]
    n_sq = int(sq.max())
    tot = np.bincount(sq, wts, n_sq + 1)[1:]
    mean = np.stack([np.bincount(sq, wts * pos[:, k], n_sq + 1)[1:] / tot for k in range(2)], 1)
    second = np.stack([np.bincount(sq, wts * pos[:, k] ** 2, n_sq + 1)[1:] / tot for k in range(2)], 1)
    sizes = np.sqrt(12.0 * (second - mean**2))  # a uniform rectangle of side L has variance L^2 / 12
    return {
        "lit_st": centre[lit_any],
        "shown": np.column_stack([col[full], row[full]]),
        "shown_st": centre[full],
        "moment_sizes": sizes,
        "mean": mean,
        "pixel_mm": 1000 * np.sqrt(area[lit]),
    }


CASES = {
    "head-on": dict(pose=(0.0, 0.0, 0.0), centre=(3.0, 0.0, 1.2), normal=(-1.0, 0.0), width=2.0, cfg={}),
    "45-degree": dict(
        pose=(1.0, 1.0, math.radians(45)), centre=(3.0, 3.0, 1.3), normal=(-1.0, 0.0), width=1.4, cfg={}
    ),
    "tilt": dict(pose=(0.0, 0.0, 0.0), centre=(2.5, 0.2, 2.3), normal=(-1.0, 0.0), width=1.2, cfg={}),
    "tilt+offsets": dict(
        pose=(0.5, -0.5, math.radians(100)),
        centre=(0.2, 2.5, 2.7),
        normal=(0.0, -1.0),
        width=1.4,
        cfg={"lens_offset": 0.6, "optical_offset_m": (0.08, 0.03, 0.06)},
    ),
}


@pytest.mark.parametrize("name", list(CASES))
def test_warp_lands_undistorted_on_the_wall(name: str) -> None:
    case = CASES[name]
    cfg = dataclasses.replace(CFG, **case["cfg"])
    corners = wall_rectangle(np.array(case["centre"]), np.array(case["normal"]), case["width"])
    plan = plan_projection(case["pose"], corners, cfg, content_size=(1600, 900))
    if name.startswith("tilt"):
        assert plan.tilt_rad > math.radians(15)
    side_px = 100
    sim = simulate(plan, cfg, side_px)
    width_m, height_m = case["width"], case["width"] * 9 / 16

    # The content's corners land on the rectangle's corners within 1 cm, nothing spills outside.
    st = sim["lit_st"]
    target = np.array([[0, 0], [width_m, 0], [width_m, height_m], [0, height_m]])
    for corner in target:
        assert np.min(np.linalg.norm(st - corner, axis=1)) < 0.01
    assert st[:, 0].min() > -0.01 and st[:, 0].max() < width_m + 0.01
    assert st[:, 1].min() > -0.01 and st[:, 1].max() < height_m + 0.01

    # Every fully lit projector pixel shows, on the wall, the content point that belongs there:
    # the content -> wall map is the pure scale of a flat, unkeystoned image (to 1 mm).
    cw, ch = plan.content_size_px
    shown, wall = sim["shown"], sim["shown_st"]
    expect_col = wall[:, 0] / width_m * cw - 0.5
    expect_row = (height_m - wall[:, 1]) / height_m * ch - 0.5
    err_m = np.hypot(shown[:, 0] - expect_col, shown[:, 1] - expect_row) * width_m / cw
    assert len(err_m) > 0.5 * (sim["lit_st"].shape[0]) and err_m.max() < 0.001, err_m.max()

    # 16 x 9 checkerboard squares measured on the wall: the wall positions of each square's content
    # corners, from a least-squares homography content -> wall over all lit pixels (residual < 1 mm).
    fit, _ = cv2.findHomography(shown.astype(np.float64), wall.astype(np.float64), 0)
    mapped = cv2.perspectiveTransform(shown[None].astype(np.float64), fit)[0]
    assert np.max(np.linalg.norm(mapped - wall, axis=1)) < 0.001
    cols, rows = cw // side_px, ch // side_px
    ex, ey = np.meshgrid(np.arange(cols + 1) * side_px - 0.5, np.arange(rows + 1) * side_px - 0.5)
    grid = cv2.perspectiveTransform(np.column_stack([ex.ravel(), ey.ravel()])[None], fit)[0]
    grid = grid.reshape(rows + 1, cols + 1, 2)
    widths = np.linalg.norm(grid[:, 1:] - grid[:, :-1], axis=2)  # (rows+1, cols)
    heights = np.linalg.norm(grid[1:] - grid[:-1], axis=2)  # (rows, cols+1)
    side = width_m / cols
    assert np.all(np.abs(widths / side - 1) < 0.01) and np.all(np.abs(heights / side - 1) < 0.01)
    assert (max(widths.max(), heights.max()) - min(widths.min(), heights.min())) / side < 0.01
    sq_w = 0.5 * (widths[1:] + widths[:-1])
    sq_h = 0.5 * (heights[:, 1:] + heights[:, :-1])
    assert np.all(np.abs(sq_w / sq_h - 1) < 0.01)
    # Cross-check with plain pixel counting (nearest neighbour, so only to pixel quantisation):
    # each square's footprint moments give its side within 3 %, its centre on the lattice within 3 mm.
    sizes = sim["moment_sizes"]
    assert sizes.shape == (cols * rows, 2)
    assert np.all(np.abs(sizes / side - 1) < 0.03), (sizes.min(), sizes.max(), side)
    jj, ii = np.meshgrid(np.arange(cols), np.arange(rows))
    expect = np.column_stack([(jj.ravel() + 0.5) * side, height_m - (ii.ravel() + 0.5) * side])
    assert np.max(np.linalg.norm(sim["mean"] - expect, axis=1)) < 0.003

    # The reported footprint matches the simulated pixel size on the wall.
    assert abs(plan.mm_per_px - np.sqrt(np.mean(sim["pixel_mm"] ** 2))) < 0.02 * plan.mm_per_px
    assert plan.mm_per_px_min <= np.median(sim["pixel_mm"]) <= plan.mm_per_px_max


def test_warped_test_pattern_colours_match_the_wall() -> None:
    """Every projector pixel well inside a checker square of the wall shows that square's colour."""
    corners = wall_rectangle(np.array([3.0, 3.0, 1.3]), np.array([-1.0, 0.0]), 1.4)
    pattern = test_pattern(1920, 1080)
    plan = plan_projection((1.0, 1.0, math.radians(45)), corners, CFG, content_size=(1920, 1080))
    warped = warp_content(pattern, plan)
    rng = np.random.default_rng(0)
    px = np.column_stack([rng.integers(0, 1920, 20000), rng.integers(0, 1080, 20000)]).astype(float)
    st = cast_to_wall(px, plan, CFG)
    width_m, height_m = 1.4, 1.4 * 9 / 16
    # Content pixel (column, row) of each wall point, from the wall geometry alone.
    col = st[:, 0] / width_m * 1920 - 0.5
    row = (height_m - st[:, 1]) / height_m * 1080 - 0.5
    inside = (col > 3) & (col < 1916) & (row > 3) & (row < 1076)
    ci, ri = np.round(col[inside]).astype(int), np.round(row[inside]).astype(int)
    # Keep samples whose 7x7 content neighbourhood is one colour (away from square edges).
    win = cv2.erode(pattern[..., 0], np.ones((7, 7), np.uint8)) == cv2.dilate(
        pattern[..., 0], np.ones((7, 7))
    )
    keep = win[ri, ci]
    assert keep.sum() > 3000
    got = warped[px[inside][keep, 1].astype(int), px[inside][keep, 0].astype(int)]
    np.testing.assert_array_equal(got, pattern[ri[keep], ci[keep]])
    outside = ~(
        (st[:, 0] > -0.01) & (st[:, 0] < width_m + 0.01) & (st[:, 1] > -0.01) & (st[:, 1] < height_m + 0.01)
    )
    assert np.all(warped[px[outside, 1].astype(int), px[outside, 0].astype(int)] == 0)


def test_head_on_at_3m_is_pure_scale_and_shift() -> None:
    corners = wall_rectangle(np.array([3.0, 0.0, 1.2]), np.array([-1.0, 0.0]), 2.0)
    plan = plan_projection((0.0, 0.0, 0.0), corners, CFG, content_size=(1920, 1080))
    hom = plan.homography
    assert plan.pan_rad == pytest.approx(0.0, abs=1e-12) and plan.tilt_rad == pytest.approx(0.0, abs=1e-12)
    assert abs(hom[0, 1]) < 1e-9 and abs(hom[1, 0]) < 1e-9
    assert abs(hom[2, 0]) < 1e-12 and abs(hom[2, 1]) < 1e-12
    # 2 m at 3 m with fx = 1.2 * 1920 = 2304 px: 1536 px wide, 1920 content px -> scale 0.8, centred.
    assert hom[0, 0] == pytest.approx(0.8, rel=1e-6) and hom[1, 1] == pytest.approx(0.8, rel=1e-6)
    assert hom[0, 2] == pytest.approx(959.5 - 0.8 * 959.5, abs=1e-3)
    assert hom[1, 2] == pytest.approx(539.5 - 0.8 * 539.5, abs=1e-3)
    assert plan.mm_per_px == pytest.approx(3000 / 2304, rel=1e-4)


@pytest.mark.parametrize("delta_deg", [-70.0, -10.0, 25.0, 90.0])
def test_turning_the_robot_changes_pan_by_the_same_angle(delta_deg: float) -> None:
    corners = wall_rectangle(np.array([3.0, 0.5, 1.5]), np.array([-1.0, 0.0]), 1.5)
    ref = plan_projection((0.0, 0.0, 0.0), corners, CFG, robot_heading_rad=0.0)
    delta = math.radians(delta_deg)
    turned = plan_projection((0.0, 0.0, 0.0), corners, CFG, robot_heading_rad=delta)
    assert ref.pan_rad - turned.pan_rad == pytest.approx(delta, abs=1e-9)
    assert turned.tilt_rad == pytest.approx(ref.tilt_rad, abs=1e-9)
    np.testing.assert_allclose(turned.projector_to_map, ref.projector_to_map, atol=1e-9)
    np.testing.assert_allclose(turned.homography, ref.homography, rtol=1e-5, atol=1e-7)
    assert turned.robot_pose[2] == pytest.approx(delta)


def test_frames_follow_the_documented_conventions() -> None:
    t = projector_to_map((1.0, 2.0, 0.0), 0.0, 0.0, CFG, floor_z=0.5)
    np.testing.assert_allclose(t[:3, 3], [1.0, 2.0, 1.7])
    np.testing.assert_allclose(t[:3, 2], [1, 0, 0], atol=1e-12)  # optical z = robot forward
    np.testing.assert_allclose(t[:3, 0], [0, -1, 0], atol=1e-12)  # image right = robot right
    np.testing.assert_allclose(t[:3, 1], [0, 0, -1], atol=1e-12)  # image down = world down
    left = projector_to_map((0.0, 0.0, 0.0), math.radians(90), 0.0, CFG)
    np.testing.assert_allclose(left[:3, 2], [0, 1, 0], atol=1e-12)  # positive pan turns left
    up = projector_to_map((0.0, 0.0, math.radians(90)), 0.0, math.radians(30), CFG)
    np.testing.assert_allclose(up[:3, 2], [0, math.cos(math.radians(30)), 0.5], atol=1e-12)  # tilt up
    np.testing.assert_allclose(base_to_map(1, 2, 0.3, 0.1)[:3, 3], [1, 2, 0.1])
    off = dataclasses.replace(CFG, optical_offset_m=(0.1, 0.0, 0.05))
    t_off = projector_to_map((0.0, 0.0, 0.0), 0.0, math.radians(90), off)
    np.testing.assert_allclose(t_off[:3, 3], [-0.05, 0.0, 1.3], atol=1e-12)  # offset turns with tilt


def test_intrinsics_agree_with_the_config_fields_of_view() -> None:
    cfg = dataclasses.replace(CFG, lens_offset=0.4)
    k = intrinsics(cfg)
    np.testing.assert_allclose(k, independent_k(cfg))
    t = projector_to_map((0.0, 0.0, 0.0), 0.0, 0.0, cfg)
    lo, hi = cfg.vfov_bounds_rad
    half_h = cfg.hfov_rad / 2
    pts = np.array(
        [[10, 10 * math.tan(half_h), 1.2], [10, -10 * math.tan(half_h), 1.2]]
        + [[10, 0, 1.2 + 10 * math.tan(hi)], [10, 0, 1.2 + 10 * math.tan(lo)]]
    )
    px, depth = project_points(pts, t, k)
    np.testing.assert_allclose(px[:2, 0], [-0.5, cfg.width_px - 0.5], atol=1e-9)
    np.testing.assert_allclose(px[2:, 1], [-0.5, cfg.height_px - 0.5], atol=1e-9)
    assert np.all(depth > 0)


def test_tilt_limits_are_respected_or_reported() -> None:
    cfg = dataclasses.replace(CFG, tilt_max_deg=30.0)
    # Centring needs ~35 deg, but at the 30 deg limit the rectangle still fits: tilt is clamped.
    corners = wall_rectangle(
        np.array([3.0, 0.0, 1.2 + 3 * math.tan(math.radians(35))]), np.array([-1, 0]), 0.8
    )
    plan = plan_projection((0.0, 0.0, 0.0), corners, cfg)
    assert plan.tilt_rad == pytest.approx(math.radians(30.0), abs=1e-9)
    assert plan.image_margin_px >= 0
    assert np.all((plan.rect_corners_px >= -0.5) & (plan.rect_corners_px <= [1919.5, 1079.5]))
    # Far above: no allowed tilt shows it.
    high = wall_rectangle(np.array([3.0, 0.0, 1.2 + 3 * math.tan(math.radians(55))]), np.array([-1, 0]), 0.8)
    with pytest.raises(UnreachableProjection, match="tilt .* limits"):
        plan_projection((0.0, 0.0, 0.0), high, cfg)
    low = wall_rectangle(np.array([3.0, 0.0, 1.2 - 3 * math.tan(math.radians(40))]), np.array([-1, 0]), 0.8)
    with pytest.raises(UnreachableProjection):
        plan_projection((0.0, 0.0, 0.0), low, CFG)


def test_pan_limits_are_respected_or_reported() -> None:
    cfg = dataclasses.replace(CFG, pan_min_deg=-90.0, pan_max_deg=90.0)
    corners = wall_rectangle(np.array([3.0, 0.0, 1.2]), np.array([-1, 0]), 1.5)
    plan = plan_projection((0.0, 0.0, 0.0), corners, cfg, robot_heading_rad=math.radians(80))
    assert plan.pan_rad == pytest.approx(math.radians(-80), abs=1e-9)
    # At heading 95 deg the needed pan (-95 deg) is clamped to -90: still fits (hfov 45 deg).
    plan = plan_projection((0.0, 0.0, 0.0), corners, cfg, robot_heading_rad=math.radians(95))
    assert plan.pan_rad == pytest.approx(math.radians(-90), abs=1e-9)
    assert plan.image_margin_px >= 0
    with pytest.raises(UnreachableProjection, match="pan"):
        plan_projection((0.0, 0.0, 0.0), corners, cfg, robot_heading_rad=math.radians(150))


def test_rectangle_larger_than_the_image_is_refused() -> None:
    corners = wall_rectangle(np.array([1.0, 0.0, 1.2]), np.array([-1.0, 0.0]), 2.0)
    with pytest.raises(UnreachableProjection, match="larger than the projector image"):
        plan_projection((0.0, 0.0, 0.0), corners, CFG)


def test_a_rectangle_that_overhangs_the_image_shrinks_only_when_allowed() -> None:
    # Head-on at 3 m the image is 3 / 1.2 = 2.5 m wide; a 2.6 m rectangle needs scale 2.5 / 2.6.
    corners = wall_rectangle(np.array([3.0, 0.0, 1.2]), np.array([-1.0, 0.0]), 2.6)
    with pytest.raises(UnreachableProjection, match="larger than the projector image"):
        plan_projection((0.0, 0.0, 0.0), corners, CFG)
    plan = plan_projection((0.0, 0.0, 0.0), corners, CFG, content_size=(1600, 900), min_scale=0.9)
    assert plan.rect_scale == pytest.approx(2.5 / 2.6, abs=2e-4)
    np.testing.assert_allclose(plan.surface_corners_m, corners)
    np.testing.assert_allclose(plan.rect_corners_m.mean(axis=0), corners.mean(axis=0), atol=1e-12)
    assert plan.image_margin_px >= 0
    # The content lands exactly on the shrunk rectangle.
    sim = simulate(plan, CFG, 100)
    w = np.linalg.norm(plan.rect_corners_m[1] - plan.rect_corners_m[0])
    h = np.linalg.norm(plan.rect_corners_m[3] - plan.rect_corners_m[0])
    for corner in np.array([[0, 0], [w, 0], [w, h], [0, h]]):
        assert np.min(np.linalg.norm(sim["lit_st"] - corner, axis=1)) < 0.01
    with pytest.raises(UnreachableProjection):
        plan_projection((0.0, 0.0, 0.0), corners, CFG, min_scale=0.97)


def test_letterbox_keeps_the_content_aspect_ratio() -> None:
    corners = wall_rectangle(np.array([3.0, 0.0, 1.2]), np.array([-1.0, 0.0]), 1.6)
    plan = plan_projection((0.0, 0.0, 0.0), corners, CFG, content_size=(800, 800))
    c = plan.content_corners_m
    w, h = np.linalg.norm(c[1] - c[0]), np.linalg.norm(c[3] - c[0])
    assert w == pytest.approx(0.9) and h == pytest.approx(0.9)
    np.testing.assert_allclose(c.mean(axis=0), corners.mean(axis=0), atol=1e-12)
    wide = plan_projection((0.0, 0.0, 0.0), corners, CFG, content_size=(2000, 500))
    c = wide.content_corners_m
    assert np.linalg.norm(c[1] - c[0]) == pytest.approx(1.6) and np.linalg.norm(c[3] - c[0]) == pytest.approx(
        0.4
    )


def test_bad_corners_are_a_clear_error() -> None:
    with pytest.raises(ProjscoreError, match="rectangle"):
        plan_projection((0.0, 0.0, 0.0), np.zeros((4, 3)), CFG)
    with pytest.raises(ProjscoreError, match="content image"):
        plan = plan_projection(
            (0.0, 0.0, 0.0), wall_rectangle(np.array([3, 0, 1.2]), np.array([-1, 0]), 1), CFG
        )
        warp_content(np.zeros((10, 10, 3), np.uint8), plan)


def test_robot_message_round_trips_the_plan() -> None:
    corners = wall_rectangle(np.array([3.0, 0.5, 1.5]), np.array([-1.0, 0.0]), 1.5)
    plan = plan_projection((0.2, 0.1, 0.0), corners, CFG, robot_heading_rad=0.4)
    msg = robot_message(plan)
    assert msg["goal"]["frame_id"] == "map"
    assert msg["goal"]["pose"]["yaw"] == pytest.approx(0.4)
    q = msg["goal"]["pose"]["orientation_xyzw"]
    assert 2 * math.atan2(q[2], q[3]) == pytest.approx(0.4)
    assert msg["ptu"]["pan"] == pytest.approx(plan.pan_rad)
    # The message alone rebuilds the projector pose.
    t = projector_to_map(
        (msg["goal"]["pose"]["x"], msg["goal"]["pose"]["y"], 0.4), msg["ptu"]["pan"], msg["ptu"]["tilt"], CFG
    )
    np.testing.assert_allclose(t, np.array(msg["projector"]["projector_to_map"]), atol=1e-12)
