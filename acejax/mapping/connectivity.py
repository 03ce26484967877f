"""Connected components on 2-D grids, with ``lax.while_loop`` and static shapes.

- :func:`flood_fill`: the cells of a mask 4-connected to seed cells. Each round fills whole
  straight runs of the mask (along rows, then columns) that touch the filled set, so the number
  of rounds grows with the number of turns a path needs, not with its length. A run fill is a
  log-depth prefix scan (Hillis–Steele doubling).
- :func:`label_cell_list`: 8-connected components of a sorted list of cells (the frontier
  cells, far fewer than the grid's), by hooking and pointer jumping along the list's
  adjacency, converging to each component's first cell.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


# Bit-packed rows: cell [i, j] is bit j % 32 of word [i, j // 32] (uint32), so a run fill along
# j moves 32 cells per word operation and one along i moves whole words.
_BITS = 32


def pack_bits(mask: jax.Array) -> jax.Array:
    """bool [nx, ny] → uint32 [nx, ceil(ny / 32)] (padding bits 0)."""
    nx, ny = mask.shape
    nw = -(-ny // _BITS)
    m = jnp.pad(mask, ((0, 0), (0, nw * _BITS - ny))).reshape(nx, nw, _BITS)
    weights = jnp.left_shift(jnp.uint32(1), jnp.arange(_BITS, dtype=jnp.uint32))
    return jnp.sum(jnp.where(m, weights, jnp.uint32(0)), axis=-1, dtype=jnp.uint32)


def unpack_bits(words: jax.Array, ny: int) -> jax.Array:
    """uint32 [nx, nw] → bool [nx, ny]."""
    nx, nw = words.shape
    bits = (words[:, :, None] >> jnp.arange(_BITS, dtype=jnp.uint32)) & jnp.uint32(1)
    return bits.reshape(nx, nw * _BITS)[:, :ny].astype(bool)


def _shift_j(x: jax.Array, k: jax.Array, reverse: bool) -> jax.Array:
    """Packed rows [nx, nw] moved by k cells along j (towards higher j unless reverse), zeros
    in; k is traced (0 ≤ k < 32·nw)."""
    nw = x.shape[1]
    q = k // _BITS
    r = (k % _BITS).astype(jnp.uint32)
    pad = jnp.zeros_like(x)
    if reverse:
        ext = jnp.concatenate([x, pad, pad], 1)
        y = jax.lax.dynamic_slice(ext, (0, q), x.shape)
        z = jax.lax.dynamic_slice(ext, (0, q + 1), x.shape)
        return jnp.where(r == 0, y, (y >> r) | (z << (_BITS - r)))
    ext = jnp.concatenate([pad, pad, x], 1)
    y = jax.lax.dynamic_slice(ext, (0, 2 * nw - q), x.shape)
    z = jax.lax.dynamic_slice(ext, (0, 2 * nw - q - 1), x.shape)
    return jnp.where(r == 0, y, (y << r) | (z >> (_BITS - r)))


def _shift_i(x: jax.Array, k: jax.Array, reverse: bool) -> jax.Array:
    """Packed rows [nx, nw] moved by k rows along i (towards higher i unless reverse), zeros
    in; k is traced (0 ≤ k < nx)."""
    nx = x.shape[0]
    pad = jnp.zeros_like(x)
    if reverse:
        return jax.lax.dynamic_slice(jnp.concatenate([x, pad], 0), (k, 0), x.shape)
    return jax.lax.dynamic_slice(jnp.concatenate([pad, x], 0), (nx - k, 0), x.shape)


def cell_list(mask: jax.Array, capacity: int):
    """The first ``capacity`` cells of a mask in flat order (i·ny + j), without a scan of the
    whole grid: (idx i32 [capacity] flat indices, ascending, nx·ny past the last; count i32 []
    of cells in the mask, which may exceed the capacity).

    On the bit-packed mask: word population counts and their prefix sums locate the word of
    the p-th cell (binary search), and a binary search over bit positions within the word finds
    the cell.
    """
    nx, ny = mask.shape
    nw = -(-ny // _BITS)
    words = pack_bits(mask).reshape(-1)
    count = jax.lax.population_count(words).astype(jnp.int32)
    upto = jnp.cumsum(count)  # cells in words [0, w]
    p = jnp.arange(capacity, dtype=jnp.int32)
    w = jnp.searchsorted(upto, p, side="right", method="scan_unrolled").astype(jnp.int32)
    w_c = jnp.minimum(w, words.shape[0] - 1)
    rank = p - (upto[w_c] - count[w_c])  # the cell is the rank-th set bit of word w
    word = words[w_c]
    bit = jnp.zeros_like(p)
    for half in (16, 8, 4, 2, 1):  # largest bit with at most ``rank`` set bits below it
        probe = bit + half
        below = jax.lax.population_count(
            word & ((jnp.uint32(1) << probe.astype(jnp.uint32)) - jnp.uint32(1)))
        bit = jnp.where(below.astype(jnp.int32) <= rank, probe, bit)
    flat = (w_c // nw) * ny + (w_c % nw) * _BITS + bit
    return jnp.where(w < words.shape[0], flat, nx * ny).astype(jnp.int32), upto[-1]


def _levels(n: int) -> int:
    """Doubling levels that span n cells: steps 1, 2, 4, … < n."""
    return max(1, (n - 1).bit_length())


def flood_fill(mask: jax.Array, seed: jax.Array) -> jax.Array:
    """bool [nx, ny]: cells of ``mask`` 4-connected (through mask cells) to a ``seed`` cell.

    Rounds of run fills along j then i until nothing changes. A run fill in one direction is a
    doubling scan: at level l, ``reach`` takes the cells 2^l back where ``open_l`` (all of the
    last 2^l cells lie in the mask) holds. The ``open_l`` depend only on the mask and are built
    once. Levels run in ``lax`` loops, so that every level's input is materialised: unrolled,
    XLA fused the levels into each other and recomputed them (3× the CPU time).
    """
    nx, ny = mask.shape
    F = pack_bits(mask)
    directions = [(_shift_j, False, _levels(ny)), (_shift_j, True, _levels(ny)),
                  (_shift_i, False, _levels(nx)), (_shift_i, True, _levels(nx))]

    def opens_of(shift, reverse, n_levels):  # [levels, nx, nw]: open_l for l = 0, 1, …
        def level(o, l):
            return o & shift(o, jnp.left_shift(1, l), reverse), o
        return jax.lax.scan(level, F, jnp.arange(n_levels))[1]

    opens = [opens_of(*d) for d in directions]

    def run_fill(x, d):
        shift, reverse, n_levels = directions[d]

        def level(l, x):
            return x | (opens[d][l] & shift(x, jnp.left_shift(1, l), reverse))
        return jax.lax.fori_loop(0, n_levels, level, x)

    def body(state):
        x, _ = state
        y = run_fill(x, 0) | run_fill(x, 1)
        y = run_fill(y, 2) | run_fill(y, 3)
        return y, jnp.any(y != x)

    S = pack_bits(seed & mask)
    out, _ = jax.lax.while_loop(lambda s: s[1], body, (S, jnp.any(S != 0)))
    return unpack_bits(out, ny)


def label_cell_list(idx: jax.Array, used: jax.Array, shape: tuple[int, int]) -> jax.Array:
    """8-connected components of a list of cells.

    idx: i32 [P] flat cell indices (i·ny + j), ascending over the ``used`` entries, which come
    first (unused entries hold values ≥ nx·ny). Returns i32 [P]: for used entries, the list
    position of the first (smallest-index) cell of their component among the listed cells;
    P for unused entries. Neighbours are looked up through a grid of list positions; then
    rounds of hooking (every edge hangs the larger of its two labels' entries under the
    smaller label) and pointer jumping run until nothing changes. At the fixed point both ends
    of every edge carry one label, which points at itself: the component's smallest position,
    the only entry that can never be hung under a smaller one.
    """
    nx, ny = shape
    P = idx.shape[0]
    ci, cj = idx // ny, idx % ny
    pos = jnp.arange(P, dtype=jnp.int32)
    # list position of every listed cell on the grid (−1 elsewhere; the extra last entry
    # absorbs unused entries)
    where = jnp.full(nx * ny + 1, -1, jnp.int32).at[jnp.where(used, idx, nx * ny)].set(
        jnp.where(used, pos, -1))
    nbrs = []
    for di, dj in ((0, 1), (1, -1), (1, 0), (1, 1)):  # half the 8-neighbourhood: each edge once
        a, b = ci + di, cj + dj
        inside = used & (a >= 0) & (a < nx) & (b >= 0) & (b < ny)
        k = where[jnp.where(inside, a * ny + b, nx * ny)]
        nbrs.append(jnp.where(k >= 0, k, pos))  # no neighbour: point at itself
    nbrs = jnp.stack(nbrs)  # [4, P]
    src = jnp.broadcast_to(pos, nbrs.shape)

    def body(state):
        parent, _ = state
        a, b = parent[src], parent[nbrs]
        # hang the larger label of every edge under the smaller (labels only ever decrease,
        # so no cycles), then two pointer jumps; repeat until nothing moves
        hooked = parent.at[jnp.maximum(a, b).reshape(-1)].min(jnp.minimum(a, b).reshape(-1))
        new = hooked[hooked]
        new = new[new]
        return new, jnp.any(new != parent)

    # unused entries point at the extra entry P, a root of its own
    parent = jnp.concatenate([jnp.where(used, pos, P), jnp.array([P], jnp.int32)])
    nbrs = jnp.where(used[None, :], nbrs, P)
    src = jnp.where(used[None, :], src, P)
    out, _ = jax.lax.while_loop(lambda st: st[1], body, (parent, jnp.any(used)))
    return out[:P]
