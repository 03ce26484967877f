"""Navigable grid of a triangle mesh (ground truth), on the same grids and rules as
:mod:`acejax.world.navgrid` builds for boxes.

In the level's frame (its floor at z = 0, see :mod:`acejax.world.mesh_scene`):

- floor: a cell is floor when its centre lies under a near-horizontal triangle (|n_z| >= 0.7)
  whose height there is within ``FLOOR_TOL_M`` of the floor;
- blocked: a cell is blocked when the agent's disc (radius 0.18 m) at its centre touches any
  part of a triangle inside the body band (``BODY_BOTTOM_M`` < z < height, 1.5 m) — the exact
  distance from the centre to the band-clipped triangle's footprint, as ``navgrid`` measures
  it to a box's footprint. Walkable triangles never block: those of walkable categories (floor,
  rugs, mats) and near-horizontal ones lying within ``FLOOR_TOL_M`` of the floor (uneven floor,
  thresholds), as in a scan without labels;
- navigable = floor and not blocked; reachable = the 8-connected components of the start cells.

A triangulated procedural house (``acejax.world.mesh.house_mesh``) gets the grid the box rule
gives, but for cells enclosed inside tall furniture, which no start reaches.
Host-side numpy (built once per scene).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from acejax.world.grid import GridSpec
from acejax.world.mesh_raster import (cells_under, clip_to_slab, near_mask, triangles,
                                      unit_normals)
from acejax.world.navgrid import BODY_BOTTOM_M, EIGHT, NavGrid

FLOOR_TOL_M = 0.1  # a floor surface lies within this of the level's floor height
FLOOR_MIN_NZ = 0.7  # floors are within ~45° of horizontal
FLAT_NZ = 0.9  # near-horizontal surfaces low enough to step over never block
BAND_EPS_M = 1e-5  # the band is open: faces exactly on its planes do not block
SNAP_M = 0.5  # a start off the navigable cells moves to the nearest one within this


class NavGridError(ValueError):
    """A mesh gives no navigable grid (no floor under the start, nothing navigable)."""


def floor_mask(spec: GridSpec, tri: np.ndarray, tol_m: float = FLOOR_TOL_M) -> np.ndarray:
    """[nx, ny] bool: cell centres under a floor-like triangle of tri [F, 3, 3] within
    ``tol_m`` of z = 0."""
    n, _ = unit_normals(tri)
    zlo, zhi = tri[..., 2].min(1), tri[..., 2].max(1)
    cand = (np.abs(n[:, 2]) >= FLOOR_MIN_NZ) & (zlo <= tol_m) & (zhi >= -tol_m)
    out = np.zeros(spec.shape, bool)
    for _, i, j, z in cells_under(spec, tri[cand]):
        ok = np.abs(z) <= tol_m
        out[i[ok], j[ok]] = True
    return out


def blocking_faces(tri: np.ndarray, walkable: np.ndarray | None,
                   tol_m: float = FLOOR_TOL_M) -> np.ndarray:
    """[F] bool: faces that may block (not walkable by category or by being low and flat)."""
    n, _ = unit_normals(tri)
    flat_low = (np.abs(n[:, 2]) >= FLAT_NZ) & (tri[..., 2].max(1) <= tol_m)
    block = ~flat_low
    if walkable is not None:
        block &= ~np.asarray(walkable, bool)
    return block


def blocked_mask(spec: GridSpec, tri: np.ndarray, radius_m: float = 0.18,
                 height_m: float = 1.5, bottom_m: float = BODY_BOTTOM_M) -> np.ndarray:
    """[nx, ny] bool: cells whose disc touches a triangle of tri [F, 3, 3] inside the body
    band (bottom_m, height_m)."""
    zlo, zhi = tri[..., 2].min(1), tri[..., 2].max(1)
    inband = (zhi > bottom_m + BAND_EPS_M) & (zlo < height_m - BAND_EPS_M)
    poly, count = clip_to_slab(tri[inband], bottom_m + BAND_EPS_M, height_m - BAND_EPS_M)
    return near_mask(spec, poly, count, radius_m, strict=True)


def snap_to(mask: np.ndarray, spec: GridSpec, xy, max_m: float = SNAP_M):
    """The cell (i, j) of ``mask`` nearest to world ``xy`` (its own cell first), or None when
    none lies within ``max_m``."""
    c = spec.to_cell(np.asarray(xy, np.float64))
    if spec.contains(c) and mask[c[0], c[1]]:
        return int(c[0]), int(c[1])
    cells = np.argwhere(mask)
    if not len(cells):
        return None
    d = np.linalg.norm(spec.to_world(cells) - np.asarray(xy, np.float64)[None], axis=1)
    k = int(np.argmin(d))
    return (int(cells[k, 0]), int(cells[k, 1])) if d[k] <= max_m else None


def mesh_navgrid(vertices: np.ndarray, faces: np.ndarray, spec: GridSpec, starts_xy,
                 walkable: np.ndarray | None = None, radius_m: float = 0.18,
                 height_m: float = 1.5, name: str = "<mesh>") -> tuple[NavGrid, list]:
    """The navigable grid of a mesh whose floor is at z = 0, on ``spec``.

    vertices [V, 3], faces [F, 3]; starts_xy [N, 2] world positions whose components are
    reachable (empty: the largest navigable component); walkable [F] bool faces that never
    block. Returns (NavGrid, start cells: (i, j) per start, or None where no navigable cell
    lies within ``SNAP_M``). ``NavGrid.room`` is all -1 (rooms unknown); ``start_cell`` is the
    first usable start's cell. Raises :class:`NavGridError` naming ``name`` when no start
    (or, without starts, no cell) is navigable.
    """
    tri = triangles(vertices, faces)
    floor = floor_mask(spec, tri)
    block = blocking_faces(tri, walkable)
    nav = floor & ~blocked_mask(spec, tri[block], radius_m, height_m)
    labels, n = ndimage.label(nav, structure=EIGHT)
    starts = np.asarray(starts_xy, np.float64).reshape(-1, 2)
    cells = [snap_to(nav, spec, xy) for xy in starts]
    if len(starts):
        used = [c for c in cells if c is not None]
        if not used:
            raise NavGridError(f"{name}: no navigable cell within {SNAP_M} m of any start "
                               f"(first start {[round(float(c), 2) for c in starts[0]]}, level frame)")
        comps = np.unique([labels[c] for c in used])
        start_cell = used[0]
    else:
        if n == 0:
            raise NavGridError(f"{name}: no navigable cell on the floor level")
        sizes = np.bincount(labels.ravel())[1:]
        comps = np.array([int(np.argmax(sizes)) + 1])
        start_cell = tuple(int(v) for v in np.argwhere(labels == comps[0])[0])
    reachable = np.isin(labels, comps) & nav
    return NavGrid(spec, floor, nav, reachable, np.full(spec.shape, -1, np.int32),
                   start_cell), cells


def floor_heights(vertices: np.ndarray, faces: np.ndarray, xy, z_top,
                  depth_m: float = 1.5) -> np.ndarray:
    """[N] height of the highest floor-like surface under each point xy [N, 2] between
    z_top [N] - depth_m and z_top [N] (NaN where there is none): the floor an agent standing at
    (xy, z_top) is on."""
    xy = np.asarray(xy, np.float64).reshape(-1, 2)
    z_top = np.broadcast_to(np.asarray(z_top, np.float64), (len(xy),))
    tri = triangles(vertices, faces)
    n, _ = unit_normals(tri)
    tri = tri[np.abs(n[:, 2]) >= FLOOR_MIN_NZ]
    lo, hi = tri[..., :2].min(1), tri[..., :2].max(1)
    zmin = tri[..., 2].min(1)
    out = np.full(len(xy), np.nan)
    for k, (p, zt) in enumerate(zip(xy, z_top)):
        sel = np.flatnonzero(np.all(lo <= p, 1) & np.all(hi >= p, 1) & (zmin <= zt))
        if not len(sel):
            continue
        a, b, c = tri[sel, 0], tri[sel, 1], tri[sel, 2]
        det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
        dx, dy = p[0] - a[:, 0], p[1] - a[:, 1]
        with np.errstate(invalid="ignore", divide="ignore"):
            u = (dx * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * dy) / det
            v = ((b[:, 0] - a[:, 0]) * dy - dx * (b[:, 1] - a[:, 1])) / det
        inside = (np.abs(det) > 1e-12) & (u >= -1e-9) & (v >= -1e-9) & (u + v <= 1 + 1e-9)
        z = a[:, 2] + u * (b[:, 2] - a[:, 2]) + v * (c[:, 2] - a[:, 2])
        z = z[inside & (z <= zt) & (z >= zt - depth_m)]
        if len(z):
            out[k] = z.max()
    return out
