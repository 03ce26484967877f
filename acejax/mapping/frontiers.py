"""Frontier extraction (Eq. 2) with the per-frontier quantities ACE reads, and κ (Eq. 22).

Rules, for one slot (the NumPy reference in :mod:`acejax.mapping.reference` spells the same
rules out one component at a time):

1. Frontier cells: island cells with an unexplored 8-neighbour (Eq. 2; cells outside the grid
   count as explored). At most ``max_frontier_cells`` of them, the first in flat order (i·ny+j),
   are used; the rest are counted in ``cell_overflow`` and ignored.
2. Components: 8-connected groups of the used frontier cells.
3. Angular split: seen from the agent, a component's cells subtend the smallest arc containing
   their bearings (2π minus the largest cyclic gap between sorted bearings; the first largest
   gap in sorted order). An arc wider than ``max_frontier_span_deg`` is cut into
   n = ⌈span / max_span⌉ equal sub-arcs, each cell going to the sub-arc of its bearing.
4. Pieces with fewer than ``min_frontier_cells`` cells are dropped; the M largest are kept
   (ties: earlier component by smallest flat index, then earlier sub-arc); the number of valid
   pieces beyond M is ``overflow``.
5. Per frontier: centroid f (mean cell centre); outward direction d, the normalised sum over
   its cells of the unit offsets towards their unexplored 8-neighbours (if that vanishes, the
   direction from the agent to f). Distances below are integer cell offsets from the cell
   holding f, so they and their ties are exact: the reveal mask m(F) holds the unexplored
   cells within the reveal distance whose offset o lies on the side d faces (o·d > 10⁻⁴ cell),
   kept as a (2h+1)² window whose lower corner is ``reveal_origin``;
   κ = |m(F) ∩ C_t| / (|m(F)| + ε) (Eq. 22); the navigation target is the island cell of that
   window nearest f's cell (ties: smallest flat index) or, if the window holds none, the
   frontier's own cell nearest it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import jax
import jax.numpy as jnp

from acejax.mapping.connectivity import cell_list, label_cell_list
from acejax.mapping.projection import window_start
from acejax.mapping.state import MapState

KAPPA_EPS = 1e-6  # ε of Eq. 22
# (c − f)·d must exceed this many cells for c to lie on the side d faces: offsets on the line
# through f normal to d (exactly 0, or rounding noise around it) are on neither side
HALF_PLANE_TOL = 1e-4
_NO_CELL = jnp.iinfo(jnp.int32).max
_INV_SQRT2 = float(1.0 / math.sqrt(2.0))

# The 8 neighbour offsets (di, dj).
_OFFSETS = tuple((di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1) if (di, dj) != (0, 0))


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class Frontiers:
    """Up to M frontiers of one slot (a leading axis B for a batch). Cells [i, j] of the map.

    valid:        bool [M]
    size:         i32 [M]        cells in the frontier
    centroid:     f32 [M, 2]     f, world xy (m)
    direction:    f32 [M, 2]     d, unit, towards the unexplored side
    cell_label:   i8 [nx, ny]    frontier index of each cell, −1 for none (the cell masks)
    reveal_origin: i32 [M, 2]    lower corner cell of the reveal window
    reveal_mask:  bool [M, R, R] m(F) inside the window (R = 2·⌈reveal/voxel⌉ + 3)
    kappa:        f32 [M]        κ (Eq. 22); 0 for invalid frontiers
    target_cell:  i32 [M, 2]     navigable island cell nearest f
    target_xy:    f32 [M, 2]     its centre, world xy (m)
    count:        i32 []         number of valid frontiers
    overflow:     i32 []         valid frontiers beyond M (dropped, smallest first)
    cell_overflow: i32 []        frontier cells beyond the cell capacity (ignored)
    """

    valid: jax.Array
    size: jax.Array
    centroid: jax.Array
    direction: jax.Array
    cell_label: jax.Array
    reveal_origin: jax.Array
    reveal_mask: jax.Array
    kappa: jax.Array
    target_cell: jax.Array
    target_xy: jax.Array
    count: jax.Array
    overflow: jax.Array
    cell_overflow: jax.Array

    def mask(self, k: int) -> jax.Array:
        """bool [nx, ny]: the cells of frontier k (one slot)."""
        return self.cell_label == k


def frontier_cells(explored: jax.Array, island: jax.Array) -> jax.Array:
    """Eq. 2 on the 2-D map: bool [nx, ny], island cells with an unexplored 8-neighbour
    (cells outside the grid count as explored)."""
    nx, ny = explored.shape
    unexplored = jnp.pad(~explored, 1, constant_values=False)
    any_unexp = jnp.zeros((nx, ny), bool)
    for di, dj in _OFFSETS:
        any_unexp = any_unexp | unexplored[1 + di:1 + di + nx, 1 + dj:1 + dj + ny]
    return island & any_unexp


def outward_parts(explored: jax.Array, ci: jax.Array, cj: jax.Array):
    """Per listed cell (ci, cj [P]) the sum of unit offsets (i, j) towards its unexplored
    8-neighbours, exact as axial + diagonal/√2: (axial i32 [P, 2], diagonal i32 [P, 2])."""
    nx, ny = explored.shape
    axial = jnp.zeros(ci.shape + (2,), jnp.int32)
    diag = jnp.zeros(ci.shape + (2,), jnp.int32)
    for di, dj in _OFFSETS:
        a, b = ci + di, cj + dj
        inside = (a >= 0) & (a < nx) & (b >= 0) & (b < ny)
        unexp = inside & ~explored[jnp.clip(a, 0, nx - 1), jnp.clip(b, 0, ny - 1)]
        step = jnp.where(unexp[:, None], jnp.array([di, dj], jnp.int32), 0)
        if di and dj:
            diag = diag + step
        else:
            axial = axial + step
    return axial, diag


def top_m(key: jax.Array, m: int):
    """The m largest entries of ``key`` [n] with their indices, largest first, by m argmax
    passes (cheaper than a full sort when m ≪ n; equal keys: the lower index first)."""
    vals, idxs = [], []
    for _ in range(m):
        k = jnp.argmax(key)
        vals.append(key[k])
        idxs.append(k)
        key = key.at[k].set(jnp.iinfo(key.dtype).min)
    return jnp.stack(vals), jnp.stack(idxs).astype(jnp.int32)


def bearing_levels(capacity: int) -> int:
    """Bearing quantisation levels L: a power of two with (capacity + 1)·L < 2^31."""
    return 1 << (30 - int(math.ceil(math.log2(capacity + 1))))


def bearing_key(theta, levels: int):
    """Quantised bearing i32 in [0, levels) of theta ∈ [−π, π] (float32 arithmetic)."""
    scaled = (theta + jnp.float32(math.pi)) * jnp.float32(levels / (2 * math.pi))
    return jnp.clip(scaled.astype(jnp.int32), 0, levels - 1)


def _block_reduce(x: jax.Array, is_start: jax.Array, last: jax.Array, op) -> jax.Array:
    """Per entry, ``op`` over its block of consecutive entries (blocks begin where
    ``is_start``; ``last`` [P] is each entry's block end). A segmented inclusive scan by
    doubling, read at the block ends: after level l, v[k] covers (k − 2^(l+1), k] ∩ block.
    The levels run in a ``fori_loop`` so that each level's input is materialised (unrolled,
    XLA fused the levels into each other and recomputed them: 12× the CPU time)."""
    n = x.shape[0]

    def level(l, state):
        v, f = state
        step = jnp.left_shift(1, l)
        v_prev = jax.lax.dynamic_slice(jnp.concatenate([jnp.zeros((n,), x.dtype), v]),
                                       (n - step,), (n,))
        f_prev = jax.lax.dynamic_slice(jnp.concatenate([jnp.ones((n,), bool), f]),
                                       (n - step,), (n,))
        return jnp.where(f, v, op(v_prev, v)), f | f_prev

    v, _ = jax.lax.fori_loop(0, max(1, math.ceil(math.log2(n))), level, (x, is_start))
    return v[last]


def frontiers(map_: MapState, agent_pose: jax.Array) -> Frontiers:
    """Frontiers of one slot. agent_pose: f32 [3] (x m, y m, yaw rad); yaw is unused."""
    spec = map_.spec
    nx, ny, _ = spec.shape
    s = spec.voxel_m
    P = spec.max_frontier_cells
    M = spec.max_frontiers
    n_pieces = int(math.ceil(360.0 / spec.max_frontier_span_deg - 1e-9))
    max_span = math.radians(spec.max_frontier_span_deg)
    two_pi = jnp.float32(2.0 * math.pi)
    agent_xy = jnp.asarray(agent_pose, jnp.float32)[:2]
    origin = map_.origin[:2]

    fmask = frontier_cells(map_.explored, map_.island)
    # 1. the frontier-cell list, in flat order (unused entries hold nx·ny, past every cell)
    idx, n_cells = cell_list(fmask, P)
    cell_overflow = jnp.maximum(n_cells - P, 0)
    used = jnp.arange(P) < jnp.minimum(n_cells, P)
    idx_c = jnp.minimum(idx, nx * ny - 1)
    ci = idx_c // ny
    cj = idx_c % ny
    # 2. components of the listed cells, ranked by their first (smallest flat index) cell
    root = label_cell_list(idx, used, (nx, ny))
    is_root = used & (root == jnp.arange(P))
    rank = jnp.cumsum(is_root.astype(jnp.int32)) - 1
    comp = jnp.where(used, rank[jnp.minimum(root, P - 1)], P)

    # 3. bearings from the agent, sorted within each component
    centre = origin + (jnp.stack([ci, cj], -1).astype(jnp.float32) + 0.5) * s
    rel = centre - agent_xy
    theta = jnp.arctan2(rel[:, 1], rel[:, 0])
    # one int32 sort key: component (high bits), then the bearing quantised to 2π/L (2.4e-5
    # rad for 2048 cells); bearings closer than that keep list order, which changes no gap by
    # more than the quantum
    levels = bearing_levels(P)
    order = jnp.argsort(comp * levels + bearing_key(theta, levels))
    comp_s, th_s = comp[order], theta[order]
    pos = jnp.arange(P)
    used_s = used[order]
    # a component's entries are contiguous in sorted order: the block [first, last]
    first = jnp.searchsorted(comp_s, comp_s, side="left", method="scan_unrolled")
    last = jnp.searchsorted(comp_s, comp_s, side="right", method="scan_unrolled") - 1
    start_of_block = pos == first
    nxt = jnp.minimum(pos + 1, P - 1)
    gap = jnp.where(pos == last, th_s[first] + two_pi - th_s, th_s[nxt] - th_s)
    big_gap = _block_reduce(gap, start_of_block, last, jnp.maximum)
    k_star = _block_reduce(jnp.where(gap == big_gap, pos, P), start_of_block, last, jnp.minimum)
    arc_start = th_s[jnp.where(k_star == last, first, jnp.minimum(k_star + 1, P - 1))]
    span = two_pi - big_gap
    pieces = jnp.where(span > max_span, jnp.ceil(span / max_span), 1.0)
    pieces = jnp.clip(pieces, 1.0, float(n_pieces))
    offset = jnp.mod(th_s - arc_start, two_pi)
    piece = jnp.floor(offset / jnp.maximum(span / pieces, 1e-12))
    piece = jnp.clip(piece, 0.0, pieces - 1.0).astype(jnp.int32)

    # 4. candidates (component, sub-arc): sizes from running counts per sub-arc along the
    # blocks; each candidate is represented by its first entry; keep the M largest
    n_cand = P * n_pieces
    cand = jnp.where(used_s, comp_s * n_pieces + piece, n_cand)
    one_hot = ((piece[:, None] == jnp.arange(n_pieces)) & used_s[:, None]).astype(jnp.int32)
    running = jnp.cumsum(one_hot, axis=0)  # [P, n_pieces], inclusive
    before_block = jnp.where(first > 0, running[jnp.maximum(first - 1, 0), piece], 0)
    count = running[last, piece] - before_block
    is_rep = used_s & (running[pos, piece] - before_block == 1)
    ok = is_rep & (count >= spec.min_frontier_cells)
    key = jnp.where(ok, count * n_cand + (n_cand - 1 - cand), -1)
    top_key, rep = top_m(key, M)
    valid = top_key >= 0
    overflow = jnp.maximum(jnp.sum(ok, dtype=jnp.int32) - M, 0)
    own = valid[:, None] & (cand[None, :] == cand[rep][:, None])  # [M, P] entry of frontier k
    slot = jnp.where(jnp.any(own, axis=0), jnp.argmax(own, axis=0), M)  # M = not kept

    # 5. per-frontier quantities, in cell units from exact integer sums (so that ties between
    # equidistant cells and cells on the half-plane's edge are true ties)
    ci_s, cj_s = ci[order], cj[order]
    axial, diag = outward_parts(map_.explored, ci_s, cj_s)
    per_cell = jnp.concatenate([jnp.ones((P, 1), jnp.int32), ci_s[:, None], cj_s[:, None],
                                axial, diag], -1)  # [P, 7]
    sums = jnp.sum(jnp.where(own[:, :, None], per_cell[None], 0), axis=1)  # [M, 7]
    size = sums[:, 0]
    fc = sums[:, 1:3].astype(jnp.float32) / jnp.maximum(size, 1).astype(jnp.float32)[:, None]
    fc = fc + 0.5  # f in cell units
    f = origin + fc * s
    out = sums[:, 3:5].astype(jnp.float32) + sums[:, 5:7].astype(jnp.float32) * _INV_SQRT2
    norm = jnp.sqrt(jnp.sum(out * out, axis=-1, keepdims=True))
    to_f = f - agent_xy
    to_f_norm = jnp.sqrt(jnp.sum(to_f * to_f, axis=-1, keepdims=True))
    fallback = jnp.where(to_f_norm > 1e-6, to_f / jnp.maximum(to_f_norm, 1e-12),
                         jnp.array([1.0, 0.0], jnp.float32))
    d = jnp.where(norm > 1e-6, out / jnp.maximum(norm, 1e-12), fallback)

    cell_label = jnp.full((nx, ny), -1, jnp.int8).at[
        jnp.where(slot < M, ci_s, nx), cj_s].set(slot.astype(jnp.int8), mode="drop")

    h = spec.reveal_half
    wx, wy = spec.window(h)
    f_cell = jnp.floor(fc).astype(jnp.int32)
    w_start = jax.vmap(lambda c: window_start(c, h, (wx, wy), (nx, ny)))(f_cell)
    reveal2 = int(math.floor((spec.reveal_distance_m / s) ** 2 + 1e-6))  # squared cells

    def per_frontier(start, fcell, dk):
        sl = lambda a: jax.lax.dynamic_slice(a, (start[0], start[1]), (wx, wy))
        unexp = ~sl(map_.explored)
        cov = sl(map_.coverage)
        isl = sl(map_.island)
        # integer offsets from the cell holding f: exact distances, exact ties
        oi = (start[0] + jnp.arange(wx) - fcell[0])[:, None]
        oj = (start[1] + jnp.arange(wy) - fcell[1])[None, :]
        d2 = oi * oi + oj * oj
        ahead = oi.astype(jnp.float32) * dk[0] + oj.astype(jnp.float32) * dk[1]
        m = unexp & (d2 <= reveal2) & (ahead > HALF_PLANE_TOL)
        n_m = jnp.sum(m, dtype=jnp.int32)
        kappa = jnp.sum(m & cov, dtype=jnp.int32).astype(jnp.float32) / (n_m + KAPPA_EPS)  # Eq. 22
        dd = jnp.where(isl, d2, _NO_CELL).reshape(-1)
        best = jnp.argmin(dd)  # first minimum = smallest flat index
        found = dd[best] < _NO_CELL
        tgt = start + jnp.stack([best // wy, best % wy]).astype(jnp.int32)
        return m, kappa, tgt, found

    masks, kappa, tgt, found = jax.vmap(per_frontier)(w_start, f_cell, d)

    # fallback target: the frontier's own cell nearest f's cell (ties: smallest flat index)
    oi = ci_s[None, :] - f_cell[:, :1]
    oj = cj_s[None, :] - f_cell[:, 1:]
    d2_own = jnp.where(own, oi * oi + oj * oj, _NO_CELL)
    nearest = own & (d2_own == jnp.min(d2_own, axis=1, keepdims=True))
    pick = jnp.argmin(jnp.where(nearest, idx[order][None, :], _NO_CELL), axis=1)
    own_tgt = jnp.stack([ci_s[pick], cj_s[pick]], -1)
    target = jnp.where(found[:, None], tgt, own_tgt)

    vm = valid[:, None]
    return Frontiers(
        valid=valid,
        size=jnp.where(valid, size, 0),
        centroid=jnp.where(vm, f, 0.0),
        direction=jnp.where(vm, d, 0.0),
        cell_label=cell_label,
        reveal_origin=jnp.where(vm, w_start, 0),
        reveal_mask=masks & valid[:, None, None],
        kappa=jnp.where(valid, kappa, 0.0),
        target_cell=jnp.where(vm, target, 0),
        target_xy=jnp.where(vm, origin + (target.astype(jnp.float32) + 0.5) * s, 0.0),
        count=jnp.sum(valid, dtype=jnp.int32),
        overflow=overflow,
        cell_overflow=cell_overflow,
    )


def kappa(reveal_mask: jax.Array, reveal_origin: jax.Array, coverage: jax.Array) -> jax.Array:
    """Eq. 22 against any coverage map: κ f32 [M] = |m(F) ∩ C| / (|m(F)| + ε).

    reveal_mask bool [M, R, R], reveal_origin i32 [M, 2], coverage bool [nx, ny] (one slot).
    """
    R = reveal_mask.shape[1:]

    def one(m, o):
        cov = jax.lax.dynamic_slice(coverage, (o[0], o[1]), R)
        n = jnp.sum(m, dtype=jnp.int32)
        return jnp.sum(m & cov, dtype=jnp.int32).astype(jnp.float32) / (n + KAPPA_EPS)

    return jax.vmap(one)(reveal_mask, reveal_origin)
