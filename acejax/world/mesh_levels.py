"""Floor levels of a scan, from its geometry alone, and which level each episode start is on.

A level is a large horizontal slab one can walk on with walls and furniture rising from it.
On a grid of ``cell_m`` cells over the mesh (file frame, z up):

1. every near-horizontal triangle (|n_z| >= ``FLAT_NZ``) is sampled at the cell centres it
   covers, giving (cell, height) samples;
2. candidate heights are those where the horizontal area within ``FLOOR_TOL_M`` reaches
   ``MIN_LEVEL_AREA_M2``;
3. at a candidate height z a cell is *standable* when it has a sample within ``FLOOR_TOL_M``
   of z, no sample above that up to ``HEADROOM_M`` (nothing over one's head: under a table,
   a bed, a slab above) and no geometry of the body band within half a cell of its centre;
   the candidate's region is the largest 8-connected component of standable cells and its
   height the median over the region of each cell's highest sample within the tolerance (the
   top of the slab, not its underside);
4. a candidate is a level when its region covers ``MIN_LEVEL_AREA_M2`` and is *enclosed*: at
   least ``MIN_ENCLOSED`` of the cells along the region's outer border (holes in it filled:
   an unscanned patch of floor is no drop) are obstructed in the body band (walls,
   furniture) rather than open drops. A bed top or a table is too small, and open on
   most sides; the upper side of a ceiling has nothing rising from it.

Of levels closer than ``STOREY_M`` in height, only the one with the larger region is kept: a
bed top in a corner, enclosed on two sides, is not a storey above the floor it stands on
(and a split level of a few steps is not simulated apart from its storey).

Starts are matched to a level by the floor under them (the highest horizontal surface from
``START_PROBE_M`` above the start down): within ``FLOOR_TOL_M`` of a level's height, else the
start is on no level and gets a reason. Host-side numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from acejax.world.grid import GridSpec
from acejax.world.mesh_navgrid import FLAT_NZ, FLOOR_TOL_M, floor_heights
from acejax.world.mesh_raster import (cells_under, clip_to_slab, near_mask, triangles,
                                      unit_normals)
from acejax.world.navgrid import EIGHT

LEVEL_CELL_M = 0.1  # the grid levels are found on
MIN_LEVEL_AREA_M2 = 4.0  # a level's walkable region covers at least this
HEADROOM_M = 1.5  # a standable cell has no horizontal surface this far above its floor
BAND_M = (0.2, 1.5)  # obstructions (walls, furniture sides) are looked for in this band
MIN_ENCLOSED = 0.5  # fraction of a level region's border that is obstructed
SLAB_M = 0.3  # candidate heights closer than this are one (a slab's top and underside)
STOREY_M = 2.0  # levels are at least this far apart: of closer ones, the larger region
START_PROBE_M = 0.3  # a start's floor is searched from this above the start down


@dataclass(frozen=True)
class FloorLevel:
    """One floor level: z its height (file frame, m); area_m2 its walkable region's area;
    enclosed the obstructed fraction of the region's border."""

    z: float
    area_m2: float
    enclosed: float


def _samples(tri: np.ndarray, spec: GridSpec) -> tuple[np.ndarray, np.ndarray]:
    """(flat cell index [S], height [S]) of horizontal triangles of tri at cell centres."""
    n, _ = unit_normals(tri)
    flat = tri[np.abs(n[:, 2]) >= FLAT_NZ]
    cells, zs = [], []
    for _, i, j, z in cells_under(spec, flat):
        cells.append(i * spec.shape[1] + j)
        zs.append(z)
    if not cells:
        return np.zeros(0, np.int64), np.zeros(0)
    return np.concatenate(cells), np.concatenate(zs)


def _candidate_heights(z: np.ndarray, cell_area: float) -> list[float]:
    """Heights where the horizontal area within about FLOOR_TOL_M reaches the minimum: bins
    of FLOOR_TOL_M / 2, the largest windowed areas first, none within SLAB_M of a larger one
    (on ties the higher: a slab's top). Each height is the 90th percentile of the samples in
    its window (the top of a slab whose underside falls in the same window)."""
    step = FLOOR_TOL_M / 2
    k = np.floor(z / step).astype(np.int64)
    k0 = int(k.min())
    hist = np.bincount(k - k0).astype(np.float64) * cell_area
    w = 2  # +- FLOOR_TOL_M
    win = np.convolve(hist, np.ones(2 * w + 1), mode="same")
    r = int(round(SLAB_M / step))
    order = sorted(np.flatnonzero(win >= MIN_LEVEL_AREA_M2), key=lambda b: (-win[b], -b))
    taken: list[int] = []
    for b in order:
        if all(abs(b - t) >= r for t in taken):
            taken.append(int(b))
    out = []
    for b in sorted(taken):
        sel = np.abs(k - k0 - b) <= w
        out.append(float(np.percentile(z[sel], 90)))
    return out


def floor_levels(vertices: np.ndarray, faces: np.ndarray,
                 cell_m: float = LEVEL_CELL_M) -> list[FloorLevel]:
    """The floor levels of a mesh (vertices [V, 3] z up, faces [F, 3]), ascending by height
    (see the module docstring). Empty when nothing qualifies."""
    tri = triangles(vertices, faces)
    if not len(tri):
        return []
    lo = tri[..., :2].reshape(-1, 2).min(0) - cell_m
    hi = tri[..., :2].reshape(-1, 2).max(0) + cell_m
    shape = tuple(int(math.ceil((b - a) / cell_m)) for a, b in zip(lo, hi))
    spec = GridSpec((float(lo[0]), float(lo[1])), cell_m, shape)
    cell, z = _samples(tri, spec)
    if not len(z):
        return []
    ncell = shape[0] * shape[1]
    cands = []
    for zc in _candidate_heights(z, cell_m * cell_m):
        on = np.abs(z - zc) <= FLOOR_TOL_M
        top = np.full(ncell, -np.inf)
        np.maximum.at(top, cell[on], z[on])
        over = (z > zc + FLOOR_TOL_M) & (z <= zc + HEADROOM_M)
        covered = np.zeros(ncell, bool)
        covered[cell[over]] = True
        stand = (np.isfinite(top) & ~covered).reshape(shape)
        bound = float(stand.sum()) * cell_m * cell_m  # the region's area is at most this
        if bound >= MIN_LEVEL_AREA_M2:
            cands.append((bound, zc, top.reshape(shape), covered.reshape(shape), stand))
    zlo, zhi = tri[..., 2].min(1), tri[..., 2].max(1)
    kept: list[FloorLevel] = []
    # the largest first: a candidate a storey's height from a larger level is skipped before
    # its (costly) obstruction mask is drawn
    for bound, zc, top, covered, stand in sorted(cands, key=lambda c: (-c[0], c[1])):
        if any(abs(zc - k.z) < STOREY_M - FLOOR_TOL_M and k.area_m2 >= bound for k in kept):
            continue
        z0, z1 = zc + BAND_M[0], zc + BAND_M[1]
        poly, count = clip_to_slab(tri[(zhi > z0) & (zlo < z1)], z0, z1)
        obstructed = near_mask(spec, poly, count, 0.5 * cell_m, strict=False)
        labels, n = ndimage.label(stand & ~obstructed, structure=EIGHT)
        if n == 0:
            continue
        region = labels == int(np.argmax(np.bincount(labels.ravel())[1:])) + 1
        area = float(region.sum()) * cell_m * cell_m
        # the outer border only: holes inside (unscanned floor, furniture) are no drop
        outer = ndimage.binary_fill_holes(region)
        ring = ndimage.binary_dilation(outer, structure=EIGHT) & ~outer
        enclosed = float((obstructed | covered)[ring].mean()) if ring.any() else 0.0
        if area < MIN_LEVEL_AREA_M2 or enclosed < MIN_ENCLOSED:
            continue
        f = FloorLevel(float(np.median(top[region])), area, enclosed)
        if all(abs(f.z - k.z) >= STOREY_M or f.area_m2 > k.area_m2 for k in kept):
            kept = [k for k in kept if abs(f.z - k.z) >= STOREY_M] + [f]
    return sorted(kept, key=lambda f: f.z)


def start_levels(vertices: np.ndarray, faces: np.ndarray, levels: list[FloorLevel],
                 starts_xyz) -> tuple[np.ndarray, list[str]]:
    """Which level each start [N, 3] (file frame) is on: (level index [N], -1 where none;
    reasons [N], "" for a start on a level, else why it is on none)."""
    s = np.asarray(starts_xyz, np.float64).reshape(-1, 3)
    if not len(s):
        return np.zeros(0, np.int64), []
    under = floor_heights(vertices, faces, s[:, :2], s[:, 2] + START_PROBE_M)
    zs = np.array([lv.z for lv in levels], np.float64)
    out = np.full(len(s), -1, np.int64)
    why = [""] * len(s)
    for k, h in enumerate(under):
        if not np.isfinite(h):
            why[k] = "no floor under the start"
            continue
        if len(zs):
            d = np.abs(zs - h)
            best = int(np.argmin(d))
            if d[best] <= FLOOR_TOL_M:
                out[k] = best
                continue
            below = np.flatnonzero(zs <= h)
            if len(below):
                b = int(below[-1])
                why[k] = (f"stands on a surface at z={h:.2f} m, {h - zs[b]:.2f} m above floor "
                          f"level L{b} (z={zs[b]:.2f} m): furniture, not a floor")
                continue
        why[k] = f"stands on a surface at z={h:.2f} m, which is no floor level of the scan"
    return out, why
