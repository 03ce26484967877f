"""Plain NumPy reference of the mapping kernels: one slot, slow and obvious, for tests and
benchmarks only (never on a hot path).

Each function restates a rule of the JAX kernels directly: the voxels "within the integration
range" are found by testing the distance of every voxel of the range's bounding box; islands and
components are breadth-first searches; frontiers are handled one component at a time. The rules
themselves are documented in :mod:`acejax.mapping.tsdf`, :mod:`acejax.mapping.coverage` and
:mod:`acejax.mapping.frontiers`.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from acejax.mapping.frontiers import HALF_PLANE_TOL, KAPPA_EPS, bearing_levels
from acejax.mapping.state import TSDF_SCALE, MapSpec, MapState


@dataclass
class RefMap:
    """One slot's maps as NumPy arrays (fields and dtypes as in MapState)."""

    spec: MapSpec
    origin: np.ndarray
    tsdf: np.ndarray
    weight: np.ndarray
    explored: np.ndarray
    obstacle: np.ndarray
    coverage: np.ndarray
    island: np.ndarray
    agent_cell: np.ndarray

    @staticmethod
    def empty(spec: MapSpec, origin) -> "RefMap":
        nx, ny, nz = spec.shape
        return RefMap(spec, np.asarray(origin, np.float32).copy(),
                      np.zeros((nx, ny, nz), np.int8), np.zeros((nx, ny, nz), np.uint8),
                      np.zeros((nx, ny), bool), np.zeros((nx, ny), bool),
                      np.zeros((nx, ny), bool), np.zeros((nx, ny), bool), np.zeros(2, np.int32))

    @staticmethod
    def from_state(m: MapState) -> "RefMap":
        """Copy of a single-slot MapState."""
        return RefMap(m.spec, *(np.array(getattr(m, k)) for k in (
            "origin", "tsdf", "weight", "explored", "obstacle", "coverage", "island",
            "agent_cell")))

    def copy(self) -> "RefMap":
        return RefMap(self.spec, *(getattr(self, k).copy() for k in (
            "origin", "tsdf", "weight", "explored", "obstacle", "coverage", "island",
            "agent_cell")))


def _voxels_near(spec: MapSpec, origin, centre, radius, ks):
    """Indices (i, j, k) and centres of the voxels (levels ``ks``) within ``radius`` of
    ``centre`` (3-D distance), searched over the bounding box of the sphere."""
    s = spec.voxel_m
    nx, ny, _ = spec.shape
    lo = np.floor((centre[:2] - radius - origin[:2]) / s).astype(int) - 1
    hi = np.floor((centre[:2] + radius - origin[:2]) / s).astype(int) + 2
    i = np.arange(max(lo[0], 0), min(hi[0], nx))
    j = np.arange(max(lo[1], 0), min(hi[1], ny))
    I, J, Kk = np.meshgrid(i, j, np.asarray(ks), indexing="ij")
    P = origin[None, :] + (np.stack([I, J, Kk], -1).reshape(-1, 3) + 0.5) * s
    near = np.sum((P - centre) ** 2, -1) <= radius * radius
    return I.reshape(-1)[near], J.reshape(-1)[near], Kk.reshape(-1)[near], P[near]


def _project(P, K, T):
    """World points [N, 3] → camera z, nearest pixel (u, v) as ints."""
    R, t = T[:3, :3].astype(np.float64), T[:3, 3].astype(np.float64)
    pc = (P - t) @ R  # Rᵀ (p − t)
    z = pc[:, 2]
    safe = np.where(z > 1e-6, z, 1.0)
    u = (K[0, 0] * pc[:, 0] + K[0, 1] * pc[:, 1]) / safe + K[0, 2]
    v = (K[1, 0] * pc[:, 0] + K[1, 1] * pc[:, 1]) / safe + K[1, 2]
    return z, np.floor(u + 0.5).astype(int), np.floor(v + 0.5).astype(int)


def _lookup(depth, z, u, v):
    H, W = depth.shape
    in_image = (z > 1e-6) & (u >= 0) & (u < W) & (v >= 0) & (v < H)
    d = np.zeros(z.shape)
    d[in_image] = depth[v[in_image], u[in_image]]
    return in_image, d


def integrate(m: RefMap, depth, K, T_c2w) -> RefMap:
    """Reference of :func:`acejax.mapping.tsdf.integrate` (depth [V, H, W], K [V, 3, 3],
    T_c2w [V, 4, 4])."""
    m = m.copy()
    spec = m.spec
    origin = m.origin.astype(np.float64)
    nz = spec.shape[2]
    k0, k1 = spec.body_band
    for view in range(len(depth)):
        d_img = np.asarray(depth[view], np.float64)
        T = np.asarray(T_c2w[view], np.float64)
        Kv = np.asarray(K[view], np.float64)
        I, J, Kz, P = _voxels_near(spec, origin, T[:3, 3], spec.integration_range_m,
                                   np.arange(nz))
        z, u, v = _project(P, Kv, T)
        in_image, d = _lookup(d_img, z, u, v)
        # signed distance along the ray: (depth − z) |p − c| / z
        ray = np.linalg.norm(P - T[:3, 3], axis=-1) / np.where(z > 1e-6, z, 1.0)
        sdf = (d - z) * ray
        upd = in_image & (d > 0) & (sdf >= -spec.truncation_m)
        I, J, Kz = I[upd], J[upd], Kz[upd]
        obs = np.clip(sdf[upd] / spec.truncation_m, -1.0, 1.0)
        w_old = m.weight[I, J, Kz].astype(np.float64)
        val = (w_old * m.tsdf[I, J, Kz] / TSDF_SCALE + obs) / (w_old + 1.0)
        m.tsdf[I, J, Kz] = np.clip(np.round(val * TSDF_SCALE), -TSDF_SCALE, TSDF_SCALE)
        m.weight[I, J, Kz] = np.minimum(w_old + 1, spec.max_weight)
    # the 2-D maps straight from the whole volume
    occupied = (m.weight > 0) & (m.tsdf <= 0)
    m.explored |= np.any(m.weight > 0, axis=-1)
    m.obstacle = np.any(occupied[:, :, k0:k1], axis=-1)
    # float32, as the kernel: a camera exactly on a cell boundary lands in the same cell
    xy = np.mean(np.asarray(T_c2w, np.float32)[:, :2, 3], axis=0, dtype=np.float32)
    m.agent_cell = np.floor((xy - m.origin[:2]) / np.float32(spec.voxel_m)).astype(np.int32)
    a = tuple(m.agent_cell)
    nx, ny = spec.shape[:2]
    inside = 0 <= a[0] < nx and 0 <= a[1] < ny
    if inside:
        m.explored[a] = True
    free = m.explored & ~m.obstacle
    if inside:
        free[a] = True
    m.island = island(free, a) if inside else np.zeros_like(free)
    return m


def island(free: np.ndarray, seed) -> np.ndarray:
    """Cells of ``free`` 4-connected to ``seed`` (breadth-first search)."""
    out = np.zeros_like(free)
    if not free[seed]:
        return out
    out[seed] = True
    queue = deque([seed])
    nx, ny = free.shape
    while queue:
        i, j = queue.popleft()
        for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
            if 0 <= a < nx and 0 <= b < ny and free[a, b] and not out[a, b]:
                out[a, b] = True
                queue.append((a, b))
    return out


def coverage(m: RefMap, depth, K, T_c2w, range_m: float | None = None) -> RefMap:
    """Reference of :func:`acejax.mapping.coverage.coverage`."""
    m = m.copy()
    spec = m.spec
    r = spec.coverage_range_m if range_m is None else min(float(range_m), spec.coverage_range_m)
    origin = m.origin.astype(np.float64)
    k0, k1 = spec.coverage_band
    for view in range(len(depth)):
        T = np.asarray(T_c2w[view], np.float64)
        I, J, _, P = _voxels_near(spec, origin, T[:3, 3], r, np.arange(k0, k1))
        z, u, v = _project(P, np.asarray(K[view], np.float64), T)
        in_image, d = _lookup(np.asarray(depth[view], np.float64), z, u, v)
        ray = np.linalg.norm(P - T[:3, 3], axis=-1) / np.where(z > 1e-6, z, 1.0)
        seen = in_image & ((d <= 0) | ((d - z) * ray >= -spec.voxel_m))
        m.coverage[I[seen], J[seen]] = True
    return m


def frontier_cells(explored: np.ndarray, island_: np.ndarray):
    """(frontier bool [nx, ny], axial i64 [nx, ny, 2], diagonal i64 [nx, ny, 2]) by looping over
    the 8 offsets; a cell's outward vector = axial + diagonal/√2."""
    nx, ny = explored.shape
    unexp = np.pad(~explored, 1, constant_values=False)
    has = np.zeros((nx, ny), bool)
    axial = np.zeros((nx, ny, 2), np.int64)
    diag = np.zeros((nx, ny, 2), np.int64)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di == 0 and dj == 0:
                continue
            nb = unexp[1 + di:1 + di + nx, 1 + dj:1 + dj + ny]
            has |= nb
            (diag if di and dj else axial)[nb] += np.array([di, dj])
    return island_ & has, axial, diag


def components8(mask: np.ndarray) -> list[list[tuple[int, int]]]:
    """8-connected components, each a list of cells, ordered by their smallest flat index."""
    seen = np.zeros_like(mask)
    comps = []
    nx, ny = mask.shape
    for i in range(nx):
        for j in range(ny):
            if not mask[i, j] or seen[i, j]:
                continue
            seen[i, j] = True
            comp, queue = [], deque([(i, j)])
            while queue:
                a, b = queue.popleft()
                comp.append((a, b))
                for da in (-1, 0, 1):
                    for db in (-1, 0, 1):
                        c, d = a + da, b + db
                        if 0 <= c < nx and 0 <= d < ny and mask[c, d] and not seen[c, d]:
                            seen[c, d] = True
                            queue.append((c, d))
            comps.append(comp)
    return comps


@dataclass
class RefFrontier:
    cells: list[tuple[int, int]]
    centroid: np.ndarray
    direction: np.ndarray
    reveal_origin: np.ndarray
    reveal_mask: np.ndarray
    kappa: float
    target_cell: np.ndarray


def split_by_bearing(bearings: np.ndarray, max_span_deg: float, levels: int) -> np.ndarray:
    """Sub-arc index of each bearing (rule 3 of :mod:`acejax.mapping.frontiers`), in float32
    as the kernel so that cells on a sub-arc boundary fall on the same side. Bearings are
    sorted by their quantised key (``levels`` levels), ties in list order, as the kernel."""
    f32 = np.float32
    two_pi = f32(2.0 * math.pi)
    max_span = f32(math.radians(max_span_deg))
    scaled = (bearings.astype(f32) + f32(math.pi)) * f32(levels / (2 * math.pi))
    key = np.clip(scaled.astype(np.int32), 0, levels - 1)
    th = bearings.astype(f32)[np.argsort(key, kind="stable")]
    gaps = np.append(np.diff(th), (th[0] + two_pi) - th[-1]).astype(f32)
    k = int(np.argmax(gaps))  # the first widest gap
    start = th[(k + 1) % len(th)]
    span = f32(two_pi - gaps[k])
    n_max = int(math.ceil(360.0 / max_span_deg - 1e-9))
    n = f32(min(np.ceil(span / max_span), n_max)) if span > max_span else f32(1.0)
    offset = np.mod(bearings.astype(f32) - start, two_pi)
    width = np.maximum(f32(span / n), f32(1e-12))
    return np.clip(np.floor(offset / width), 0, n - 1).astype(int)


def frontiers(m: RefMap, agent_pose) -> tuple[list[RefFrontier], int, int]:
    """Reference of :func:`acejax.mapping.frontiers.frontiers`: (kept frontiers, largest first;
    overflow; cell_overflow)."""
    spec = m.spec
    s = spec.voxel_m
    nx, ny, _ = spec.shape
    origin = m.origin[:2].astype(np.float64)
    agent = np.asarray(agent_pose, np.float32)[:2]
    fmask, axial, diag = frontier_cells(m.explored, m.island)
    flat = np.flatnonzero(fmask)
    cell_overflow = max(len(flat) - spec.max_frontier_cells, 0)
    used = np.zeros(nx * ny, bool)
    used[flat[:spec.max_frontier_cells]] = True
    candidates = []  # (count, component rank, piece, cells)
    for rank, comp in enumerate(components8(used.reshape(nx, ny))):
        comp.sort(key=lambda c: c[0] * ny + c[1])
        ij = np.array(comp)
        centre = m.origin[:2] + (ij.astype(np.float32) + np.float32(0.5)) * np.float32(s)
        rel = centre - agent
        bearing = np.arctan2(rel[:, 1], rel[:, 0]).astype(np.float32)
        piece = split_by_bearing(bearing, spec.max_frontier_span_deg,
                                 bearing_levels(spec.max_frontier_cells))
        for p in sorted(set(piece.tolist())):
            cells = [c for c, q in zip(comp, piece) if q == p]
            if len(cells) >= spec.min_frontier_cells:
                candidates.append((len(cells), rank, p, cells))
    candidates.sort(key=lambda c: (-c[0], c[1], c[2]))
    overflow = max(len(candidates) - spec.max_frontiers, 0)
    out = []
    h = spec.reveal_half
    R = min(2 * h + 1, nx), min(2 * h + 1, ny)
    for _, _, _, cells in candidates[:spec.max_frontiers]:
        # float32 throughout, as the kernel, so that exact ties stay ties
        f32 = np.float32
        ij = np.array(cells)
        fc = ij.sum(0).astype(f32) / f32(len(cells)) + f32(0.5)  # f in cell units
        f = origin.astype(f32) + fc * f32(s)
        o = (axial[ij[:, 0], ij[:, 1]].sum(0).astype(f32)
             + diag[ij[:, 0], ij[:, 1]].sum(0).astype(f32) * f32(1.0 / math.sqrt(2.0)))
        to_f = f - agent
        if np.sqrt(np.sum(o * o)) > 1e-6:
            d = o / np.sqrt(np.sum(o * o))
        elif np.sqrt(np.sum(to_f * to_f)) > 1e-6:
            d = to_f / np.sqrt(np.sum(to_f * to_f))
        else:
            d = np.array([1.0, 0.0], f32)
        cell = np.floor(fc).astype(int)
        start = np.clip(cell - h, 0, [nx - R[0], ny - R[1]])
        # the window's cells, as integer offsets from f's cell
        oi = (start[0] + np.arange(R[0]) - cell[0])[:, None]
        oj = (start[1] + np.arange(R[1]) - cell[1])[None, :]
        d2 = oi * oi + oj * oj
        window = (slice(start[0], start[0] + R[0]), slice(start[1], start[1] + R[1]))
        ahead = oi.astype(f32) * d[0] + oj.astype(f32) * d[1]
        reveal2 = math.floor((spec.reveal_distance_m / s) ** 2 + 1e-6)
        mask = ~m.explored[window] & (d2 <= reveal2) & (ahead > HALF_PLANE_TOL)
        island_ij = np.argwhere(m.island[window])
        if len(island_ij):  # nearest island cell of the window; ties: smallest flat index
            dd = d2[island_ij[:, 0], island_ij[:, 1]]
            best = start + island_ij[np.lexsort((island_ij[:, 1], island_ij[:, 0], dd))[0]]
        else:  # fallback: own cell nearest f's cell
            best = min(((i - cell[0]) ** 2 + (j - cell[1]) ** 2, i * ny + j, (i, j))
                       for i, j in cells)[2]
        cov = m.coverage[start[0]:start[0] + R[0], start[1]:start[1] + R[1]]
        kappa = float(np.sum(mask & cov)) / (float(np.sum(mask)) + KAPPA_EPS)  # Eq. 22
        out.append(RefFrontier(cells, f, d, start, mask, kappa, np.array(best)))
    return out, overflow, cell_overflow
