"""The largest 16:9 image on a wall grid against a brute-force search written here."""

from __future__ import annotations

import math

import numpy as np
import pytest

from projscore.rectangle import FACTOR_TIE_REL, image_sizes, search_wall


def test_image_sizes_small():
    rows, cols, width = image_sizes(2, 4, 16, 9)
    got = list(zip(rows.tolist(), cols.tolist(), np.round(width, 4).tolist()))
    assert got == [(2, 4, 3.5556), (2, 3, 3.0), (2, 2, 2.0), (1, 2, 1.7778), (1, 1, 1.0)]


def _geometry(nv, nu, px, py, zo, vs=0.1):
    """A wall along +x at y = 0 (normal +y); cell centres and elevations from (px, py, zo)."""
    row_z = (np.arange(nv) + 0.5) * vs
    col_u = (np.arange(nu) + 0.5) * vs
    rho = np.hypot(col_u - px, py)
    el = np.arctan2(row_z[:, None] - zo, rho[None, :])
    return row_z, col_u, el


def _brute(usable, el, row_z, col_u, win, vfov, px, py, zo, d_opt, d_tol):
    """Largest image (width cells), then max factor, then lowest row, column; by explicit enumeration."""
    nv, nu = usable.shape
    best = None
    cands = []
    for h in range(1, nv + 1):
        for w in range(1, nu + 1):
            img = min(float(w), 16 * h / 9)
            if math.ceil(img - 1e-12) != w or math.ceil(img * 9 / 16 - 1e-12) != h:
                continue
            for r0 in range(nv - h + 1):
                for c0 in range(nu - w + 1):
                    if c0 < win[0] or c0 + w - 1 > win[1]:
                        continue
                    if not usable[r0 : r0 + h, c0 : c0 + w].all():
                        continue
                    blk = el[r0 : r0 + h, c0 : c0 + w]
                    if blk.max() - blk.min() > vfov:
                        continue
                    uc = (col_u[c0] + col_u[c0 + w - 1]) / 2
                    zc = (row_z[r0] + row_z[r0 + h - 1]) / 2
                    rx, ry = uc - px, -py
                    rho = math.hypot(rx, ry)
                    d = math.hypot(rho, zc - zo)
                    dist_f = 1 - min(1, abs(d - d_opt) / d_tol)
                    if dist_f <= 0:
                        continue
                    cands.append((img, abs(ry) / rho * dist_f, r0, c0, h, w))
    if not cands:
        return None
    top = max(c[0] for c in cands)
    same = [c for c in cands if c[0] == top]
    fmax = max(c[1] for c in same)
    best = min((c for c in same if c[1] >= fmax * (1 - FACTOR_TIE_REL)), key=lambda c: (c[2], c[3]))
    return best


@pytest.mark.parametrize("seed", range(12))
def test_search_wall_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    nv, nu = int(rng.integers(3, 10)), int(rng.integers(4, 16))
    px, py, zo = rng.uniform(-0.5, nu * 0.1 + 0.5), rng.uniform(0.3, 2.0), rng.uniform(0.0, nv * 0.1)
    usable = rng.random((nv, nu)) > rng.uniform(0.0, 0.35)
    row_z, col_u, el = _geometry(nv, nu, px, py, zo)
    vfov = rng.uniform(0.2, 1.2)
    windows = [(0, nu - 1), (int(rng.integers(0, nu)), nu - 1), (0, int(rng.integers(0, nu))), (3, 1)]
    lo = np.array([w[0] for w in windows], np.int64)
    hi = np.array([w[1] for w in windows], np.int64)
    sizes_r, sizes_c, width = image_sizes(nv, nu, 16, 9)
    k = len(windows)
    out = [np.zeros(k, np.int64), np.zeros(k, np.int64), np.zeros(k, np.int64), np.zeros(k)]
    geo = np.array([px, py, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0])
    foot_c = (px - col_u[0]) / 0.1
    search_wall(
        usable, el, row_z, col_u, lo, hi, sizes_r, sizes_c, foot_c, zo, vfov, geo, 1.0, 1.5, False, *out
    )
    for j, win in enumerate(windows):
        expect = _brute(usable, el, row_z, col_u, win, vfov, px, py, zo, 1.0, 1.5)
        if expect is None:
            assert out[0][j] == -1
            continue
        s = out[0][j]
        assert s >= 0
        assert width[s] == pytest.approx(expect[0])
        assert (out[1][j], out[2][j]) == (expect[2], expect[3])
        assert (sizes_r[s], sizes_c[s]) == (expect[4], expect[5])
        assert out[3][j] == pytest.approx(expect[1], rel=1e-12)
