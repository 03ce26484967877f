"""Triangles against a 2-D cell grid: the planar geometry the mesh navigable grid and the mesh
view points are built from.

- :func:`clip_to_slab` cuts triangles to a height band z0 <= z <= z1 (Sutherland-Hodgman
  against two planes), giving convex polygons of at most 5 vertices.
- :func:`cells_near` enumerates (polygon, cell) pairs whose cell centre lies within a distance
  of the polygon's xy bounding box, and :func:`polygon_distance` measures the exact distance
  from a point to a polygon's xy projection (0 inside), so "a disc of radius r at the cell
  centre touches the geometry" is decided exactly, as :func:`acejax.world.navgrid.disc_blocked`
  decides it for boxes.
- :func:`cells_under` finds the cell centres covered by triangles' xy projections and the
  triangles' height there (for floors).

Polygons are padded arrays: ``poly [N, P, 3]`` with ``count [N]`` vertices used; padding slots
repeat vertex 0 (so padded edges have zero length). Host-side numpy, vectorised over pairs and
processed in chunks of bounded size.
"""

from __future__ import annotations

import numpy as np

from acejax.world.grid import GridSpec

MAX_PAIRS = 1 << 19  # (polygon, cell) pairs per chunk (bounds memory: ~100 MB of temporaries)


def triangles(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Corner positions [F, 3, 3] float64 of faces [F, 3] into vertices [V, 3]."""
    return np.asarray(vertices, np.float64)[np.asarray(faces, np.int64)]


def unit_normals(tri: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(unit normals [F, 3], areas [F] m²) of triangles [F, 3, 3] (winding order; a degenerate
    triangle gets a zero normal)."""
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(n, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = np.where(norm[:, None] > 0, n / norm[:, None], 0.0)
    return unit, norm / 2.0


def _clip_plane(poly: np.ndarray, count: np.ndarray, z: float, keep_above: bool):
    """One Sutherland-Hodgman pass against the plane at height z (keep z >= z when
    ``keep_above``, else z <= z). poly [N, P, 3] -> [N, P + 1, 3]."""
    N, P, _ = poly.shape
    k = np.arange(P)
    nxt = np.where(k[None] + 1 < count[:, None], k[None] + 1, 0)  # [N, P]
    cur = poly
    nv = np.take_along_axis(poly, nxt[..., None], axis=1)
    used = k[None] < count[:, None]
    side = (cur[..., 2] - z) if keep_above else (z - cur[..., 2])
    side_n = (nv[..., 2] - z) if keep_above else (z - nv[..., 2])
    cin, nin = side >= 0, side_n >= 0
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(cin != nin, (z - cur[..., 2]) / (nv[..., 2] - cur[..., 2]), 0.0)
    cross = cur + t[..., None] * (nv - cur)
    cross[..., 2] = np.where(cin != nin, z, cross[..., 2])
    cand = np.stack([cur, cross], 2).reshape(N, 2 * P, 3)
    valid = np.stack([used & cin, used & (cin != nin)], 2).reshape(N, 2 * P)
    order = np.argsort(~valid, axis=1, kind="stable")
    cand = np.take_along_axis(cand, order[..., None], axis=1)[:, :P + 1]
    n_out = valid.sum(1)
    slot = np.arange(P + 1)[None]
    cand = np.where((slot < n_out[:, None])[..., None], cand, cand[:, :1])
    return cand, n_out


def clip_to_slab(tri: np.ndarray, z0: float, z1: float) -> tuple[np.ndarray, np.ndarray]:
    """Triangles [N, 3, 3] clipped to z0 <= z <= z1: polygons [N, 5, 3] and vertex counts [N]
    (0 where nothing of the triangle lies in the band)."""
    count = np.full(len(tri), 3, np.int64)
    poly, count = _clip_plane(np.asarray(tri, np.float64), count, z0, True)
    poly, count = _clip_plane(poly, count, z1, False)
    return poly, count


def cells_near(spec: GridSpec, lo: np.ndarray, hi: np.ndarray, margin: float,
               max_pairs: int = MAX_PAIRS):
    """Yield chunks (rows [Q], i [Q], j [Q]) of pairs: row of a rect lo..hi [N, 2] and a grid
    cell whose centre lies within ``margin`` of that rect (cells inside the grid only)."""
    x0, y0 = spec.origin
    s = spec.cell_m
    nx, ny = spec.shape
    i0 = np.clip(np.ceil((lo[:, 0] - margin - x0) / s - 0.5), 0, nx).astype(np.int64)
    i1 = np.clip(np.floor((hi[:, 0] + margin - x0) / s - 0.5), -1, nx - 1).astype(np.int64)
    j0 = np.clip(np.ceil((lo[:, 1] - margin - y0) / s - 0.5), 0, ny).astype(np.int64)
    j1 = np.clip(np.floor((hi[:, 1] + margin - y0) / s - 0.5), -1, ny - 1).astype(np.int64)
    wi = np.maximum(i1 - i0 + 1, 0)
    wj = np.maximum(j1 - j0 + 1, 0)
    n = wi * wj
    rows = np.flatnonzero(n)
    if not len(rows):
        return
    csum = np.cumsum(n[rows])
    start = 0
    while start < len(rows):
        base = csum[start - 1] if start else 0
        stop = max(int(np.searchsorted(csum, base + max_pairs, side="right")), start + 1)
        r = rows[start:stop]
        cnt = n[r]
        rep = np.repeat(r, cnt)
        off = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        yield rep, i0[rep] + off // wj[rep], j0[rep] + off % wj[rep]
        start = stop


def cell_centres(spec: GridSpec, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return (spec.origin[0] + (i + 0.5) * spec.cell_m, spec.origin[1] + (j + 0.5) * spec.cell_m)


def polygon_distance(px: np.ndarray, py: np.ndarray, poly: np.ndarray,
                     count: np.ndarray) -> np.ndarray:
    """Distance [Q] from points (px, py) [Q] to the xy projection of polygons poly [Q, P, 3]
    (padded, ``count`` [Q] vertices): 0 inside a non-degenerate polygon, else the distance to
    its nearest edge (a polygon seen edge-on, a vertical wall, is its edges)."""
    a = poly[..., :2]
    P = a.shape[1]
    k = np.arange(P)
    nxt = np.where(k[None] + 1 < count[:, None], k[None] + 1, 0)
    b = np.take_along_axis(a, nxt[..., None], axis=1)
    p = np.stack([px, py], -1)[:, None, :]
    e = b - a
    w = p - a
    ee = np.sum(e * e, -1)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.clip(np.where(ee > 0, np.sum(w * e, -1) / ee, 0.0), 0.0, 1.0)
    d2 = np.sum((w - t[..., None] * e) ** 2, -1).min(1)
    cr = e[..., 0] * w[..., 1] - e[..., 1] * w[..., 0]
    area2 = np.sum(a[..., 0] * b[..., 1] - b[..., 0] * a[..., 1], -1)
    inside = (np.abs(area2) > 1e-12) & (np.all(cr >= 0, 1) | np.all(cr <= 0, 1))
    return np.where(inside, 0.0, np.sqrt(d2))


def near_mask(spec: GridSpec, poly: np.ndarray, count: np.ndarray, radius: float,
              strict: bool = True) -> np.ndarray:
    """[nx, ny] bool: cells whose centre is closer than ``radius`` (``strict``; else within)
    to the xy projection of any polygon (count > 0)."""
    out = np.zeros(spec.shape, bool)
    keep = count > 0
    poly, count = poly[keep], count[keep]
    if not len(poly):
        return out
    used = np.arange(poly.shape[1])[None] < count[:, None]
    big = np.where(used[..., None], poly[..., :2], np.inf)
    small = np.where(used[..., None], poly[..., :2], -np.inf)
    lo, hi = big.min(1), small.max(1)
    r2 = radius * radius
    for rows, i, j in cells_near(spec, lo, hi, radius):
        # skip cells already marked, and pairs whose bounding box is out of reach: in a
        # dense scan many small triangles share each cell
        px, py = cell_centres(spec, i, j)
        dx = np.maximum(np.maximum(lo[rows, 0] - px, px - hi[rows, 0]), 0.0)
        dy = np.maximum(np.maximum(lo[rows, 1] - py, py - hi[rows, 1]), 0.0)
        bd2 = dx * dx + dy * dy
        todo = ~out[i, j] & ((bd2 < r2) if strict else (bd2 <= r2))
        rows, i, j, px, py = rows[todo], i[todo], j[todo], px[todo], py[todo]
        d = polygon_distance(px, py, poly[rows], count[rows])
        hit = d < radius if strict else d <= radius
        out[i[hit], j[hit]] = True
    return out


def cells_under(spec: GridSpec, tri: np.ndarray):
    """Yield chunks (rows [Q], i [Q], j [Q], z [Q]): cells whose centre lies in the xy
    projection of triangle ``rows`` of tri [N, 3, 3] (edges included), and the triangle's
    height at that centre. Triangles seen edge-on from above cover nothing."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    keep = np.flatnonzero(np.abs(det) > 1e-12)
    if not len(keep):
        return
    lo, hi = tri[keep, :, :2].min(1), tri[keep, :, :2].max(1)
    for rows, i, j in cells_near(spec, lo, hi, 0.0):
        t = keep[rows]
        px, py = cell_centres(spec, i, j)
        A, B, C, D = a[t], b[t], c[t], det[t]
        u = ((px - A[:, 0]) * (C[:, 1] - A[:, 1]) - (C[:, 0] - A[:, 0]) * (py - A[:, 1])) / D
        v = ((B[:, 0] - A[:, 0]) * (py - A[:, 1]) - (px - A[:, 0]) * (B[:, 1] - A[:, 1])) / D
        eps = 1e-9
        inside = (u >= -eps) & (v >= -eps) & (u + v <= 1 + eps)
        z = A[:, 2] + u * (B[:, 2] - A[:, 2]) + v * (C[:, 2] - A[:, 2])
        yield t[inside], i[inside], j[inside], z[inside]
