"""Support relations of a labelled mesh: which object each object stands on, from geometry.

``Instance.support_id`` means what the procedural generator means by it
(:mod:`acejax.world.house`): the object whose top surface this object stands on, -1 for the
floor (or for nothing: a picture on a wall). Structure (floor, wall, ceiling, door) and
walkable surfaces (rugs) never support anything here, and have no support themselves.

Object A rests on object B when
- contact: a near-horizontal surface of B lies within ``REST_TOL_M`` of A's bottom (its lowest
  point), under A or within ``CONTACT_M`` of A's footprint (a scan does not see the part of
  B's top that A covers);
- overlap: B's filled footprint (its footprint and the convex hull of it, so that the unseen
  hole under A counts) covers at least ``MIN_OVERLAP`` of A's footprint;
- B reaches lower than A (``BELOW_M``): two objects side by side on one shelf are not each
  other's support.
Of several such B, the one covering most of A's footprint. Footprints and surfaces are
rasterised on a ``cell_m`` grid: the cells whose centres lie under an instance's triangles
(footprint) and under its near-horizontal triangles, with their heights (surfaces).
Vectorised numpy over (triangle, cell) pairs; loops over instances (hulls) and over the pairs
in contact (overlap); host-side, once per level built from a scan.
"""

from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from acejax.world.category_names import STRUCTURE, is_walkable
from acejax.world.grid import GridSpec
from acejax.world.mesh_navgrid import FLAT_NZ
from acejax.world.mesh_raster import cells_under, triangles, unit_normals

SUPPORT_CELL_M = 0.02  # raster of footprints and surfaces
REST_TOL_M = 0.03  # A's bottom within this of B's surface
MIN_OVERLAP = 0.5  # B's filled footprint under at least this fraction of A's footprint
CONTACT_M = 0.1  # B's surface is looked for up to this far round A's footprint
BELOW_M = 0.01  # B's lowest point at least this below A's


def _pairs(spec: GridSpec, tri: np.ndarray, inst: np.ndarray):
    """(instance [Q], flat cell [Q], height [Q]) of tri's [N, 3, 3] cell coverage."""
    out_i, out_c, out_z = [], [], []
    for rows, i, j, z in cells_under(spec, tri):
        out_i.append(inst[rows])
        out_c.append(i * spec.shape[1] + j)
        out_z.append(z)
    if not out_i:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
    return np.concatenate(out_i), np.concatenate(out_c), np.concatenate(out_z)


def _per_instance(inst: np.ndarray, cells: np.ndarray, ny: int, grow: int):
    """Per instance of the unique (inst, cell) pairs: (ids [N], filled footprint cells [N]
    lists, footprint grown by ``grow`` cells [N] lists), flat cell indices."""
    import cv2

    order = np.argsort(inst, kind="stable")
    inst, cells = inst[order], cells[order]
    ids, first = np.unique(inst, return_index=True)
    filled, grown = [], []
    square = np.ones((2 * grow + 1, 2 * grow + 1), np.uint8)
    for c in np.split(cells, first[1:]):
        i, j = c // ny, c % ny
        i0, j0 = i.min() - grow, j.min() - grow
        img = np.zeros((i.max() - i0 + grow + 1, j.max() - j0 + grow + 1), np.uint8)
        img[i - i0, j - j0] = 1
        hull = img.copy()
        pts = np.stack([j - j0, i - i0], 1).astype(np.int32)  # (x = column, y = row)
        cv2.fillConvexPoly(hull, cv2.convexHull(pts), 1)
        for out, m in ((filled, hull), (grown, cv2.dilate(img, square))):
            a, b = np.nonzero(m)
            out.append((a + i0) * ny + (b + j0))
    return ids, filled, grown


def support_ids(vertices: np.ndarray, faces: np.ndarray, face_instance: np.ndarray,
                categories: Mapping[int, str], cell_m: float = SUPPORT_CELL_M) -> dict[int, int]:
    """Instance id -> the id of the object it rests on, for every object that rests on one
    (see the module docstring). vertices [V, 3] z up (m), faces [F, 3], face_instance [F]
    (-1 unlabelled); categories: instance id -> vocabulary category."""
    fi = np.asarray(face_instance, np.int64)
    objects = np.array(sorted(i for i, c in categories.items()
                              if i >= 0 and c and c not in STRUCTURE and not is_walkable(c)),
                       np.int64)
    sel = np.flatnonzero(np.isin(fi, objects))
    if len(objects) < 2 or not len(sel):
        return {}
    tri = triangles(vertices, faces)[sel]
    inst = fi[sel]
    lo = tri[..., :2].reshape(-1, 2).min(0) - cell_m
    hi = tri[..., :2].reshape(-1, 2).max(0) + cell_m
    shape = tuple(int(math.ceil((b - a) / cell_m)) for a, b in zip(lo, hi))
    spec = GridSpec((float(lo[0]), float(lo[1])), cell_m, shape)
    n_inst = int(objects.max()) + 1
    zmin = np.full(n_inst, np.inf)
    np.minimum.at(zmin, inst, tri[..., 2].min(1))
    # footprints: unique (instance, cell)
    a_i, a_c, _ = _pairs(spec, tri, inst)
    ncell = shape[0] * shape[1]
    foot = np.unique(a_i * ncell + a_c)
    a_i, a_c = foot // ncell, foot % ncell
    area = np.bincount(a_i, minlength=n_inst)
    ids, filled, grown = _per_instance(a_i, a_c, shape[1], int(round(CONTACT_M / cell_m)))
    slot = {int(x): k for k, x in enumerate(ids)}
    # surfaces: near-horizontal triangles' (instance, cell, height), sorted by cell
    n, _ = unit_normals(tri)
    flat = np.abs(n[:, 2]) >= FLAT_NZ
    b_i, b_c, b_z = _pairs(spec, tri[flat], inst[flat])
    order = np.argsort(b_c, kind="stable")
    b_i, b_c, b_z = b_i[order], b_c[order], b_z[order]
    # contact: join A's grown footprint with the surfaces of every instance at those cells
    g_i = np.concatenate([np.full(len(g), x, np.int64) for x, g in zip(ids, grown)])
    g_c = np.concatenate(grown)
    start = np.searchsorted(b_c, g_c, side="left")
    cnt = np.searchsorted(b_c, g_c, side="right") - start
    rep = np.repeat(np.arange(len(g_c)), cnt)
    k = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt) + start[rep]
    ai, bi, bz = g_i[rep], b_i[k], b_z[k]
    ok = (bi != ai) & (np.abs(bz - zmin[ai]) <= REST_TOL_M) & (zmin[bi] < zmin[ai] - BELOW_M)
    pairs = np.unique(ai[ok] * n_inst + bi[ok])
    # overlap of A's footprint with B's filled footprint, per candidate pair
    own = dict(zip(*np.unique(a_i, return_index=True)))
    best: dict[int, tuple[float, int]] = {}
    for a, b in zip((pairs // n_inst).tolist(), (pairs % n_inst).tolist()):
        mine = a_c[own[a]:own[a] + area[a]]
        frac = float(np.isin(mine, filled[slot[b]]).sum()) / area[a]
        if frac >= MIN_OVERLAP and frac > best.get(a, (0.0, -1))[0]:
            best[a] = (frac, b)
    return {a: b for a, (_, b) in sorted(best.items())}
