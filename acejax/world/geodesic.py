"""Geodesic distance fields on the 8-connected navigable grid (pure JAX, batched).

The metric is the 8-connected grid's: a move to an axis neighbour costs 1 cell, a diagonal move
√2 cells, both endpoints must be free (navigable); distance is in metres (cells × ``cell_m``).
Fields are exact for that metric: a path length is carried as the integer pair (a, b) — a axis
moves, b diagonal moves — and the field is relaxed by min-plus updates over the 8 neighbours
(Bellman–Ford) inside a ``lax.while_loop`` until nothing changes. Comparisons use a + b·√2 in
float32; only the final value is rounded, so errors do not accumulate along long paths. Each cell
converges to its shortest (a, b) pair, which is unique (√2 is irrational, and on grids of paths
up to ~1,000 cells the nearest two path lengths differ by far more than float32's rounding), so
every relaxation order that runs to convergence gives the same bits.

Two orders (speed only): Jacobi sweeps of the whole grid (``"jacobi"``: whole-grid elementwise
kernels, for accelerators), and line passes (``"lines"``: Gauss–Seidel down, up, right and left,
each line relaxed from the line before it, so one pass carries a distance across the whole grid;
a winding house converges in a handful of rounds where Jacobi needs one sweep per cell of path,
~10x less work on a CPU).

Written for one field ([nx, ny]) and ``jax.vmap``-ed for batches of source sets and/or scenes
(:func:`distance_fields`); shapes are static, one compilation serves every scene of a grid size.
Shortest paths are extracted by descending a field (:func:`descend`), also jit/vmap-able.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from acejax.programs import program

SQRT2 = math.sqrt(2.0)
# (di, dj) of the 8 neighbours and their step costs in cells.
OFFSETS = np.array([(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1) if (di, dj) != (0, 0)], np.int32)
DIAGONAL = np.abs(OFFSETS).sum(1) == 2
STEP_CELLS = np.where(DIAGONAL, SQRT2, 1.0).astype(np.float32)
_UNREACHED = 1 << 28  # axis-move count of cells not reached (a + b·√2 stays finite in f32)
_SWEEPS_PER_CHECK = 4  # Jacobi sweeps between convergence checks


def _neighbour(x: jnp.ndarray, di: int, dj: int, fill) -> jnp.ndarray:
    """y[i, j] = x[i + di, j + dj] (``fill`` outside the grid)."""
    nx, ny = x.shape
    p = jnp.pad(x, 1, constant_values=fill)
    return jax.lax.dynamic_slice(p, (1 + di, 1 + dj), (nx, ny))


def _value(a: jnp.ndarray, b: jnp.ndarray) -> jnp.ndarray:
    return a.astype(jnp.float32) + b.astype(jnp.float32) * jnp.float32(SQRT2)


def _relax(a, b, free, candidates):
    """(a, b) ← the best of itself and each candidate path (na, nb), on free cells only."""
    best_a, best_b, best_v = a, b, _value(a, b)
    for na, nb in candidates:
        nv = _value(na, nb)
        better = free & (nv < best_v)
        best_a = jnp.where(better, na, best_a)
        best_b = jnp.where(better, nb, best_b)
        best_v = jnp.where(better, nv, best_v)
    return best_a, best_b


def _sweep(a, b, free):
    """One Jacobi relaxation over the 8 neighbours: neighbour + step."""
    return _relax(a, b, free, ((_neighbour(a, di, dj, _UNREACHED) + (0 if diag else 1),
                                _neighbour(b, di, dj, 0) + (1 if diag else 0))
                               for (di, dj), diag in zip(OFFSETS.tolist(), DIAGONAL.tolist())))


def _shifted(line: jnp.ndarray, dj: int, fill) -> jnp.ndarray:
    """y[..., j] = line[..., j + dj] for dj in (-1, 1) (``fill`` outside the line)."""
    edge = jnp.full(line.shape[:-1] + (1,), fill, line.dtype)
    if dj < 0:
        return jnp.concatenate([edge, line[..., :-1]], -1)
    return jnp.concatenate([line[..., 1:], edge], -1)


def _relax_line(prev_a, prev_b, a, b, free):
    """One line (a, b) [n] relaxed from its 3 neighbours on the (already relaxed) previous
    line: the one across (an axis move) and the two diagonal ones."""
    return _relax(a, b, free, ((_shifted(prev_a, -1, _UNREACHED), _shifted(prev_b, -1, 0) + 1),
                               (prev_a + 1, prev_b),
                               (_shifted(prev_a, 1, _UNREACHED), _shifted(prev_b, 1, 0) + 1)))


def _line_pass(a, b, free):
    """Gauss–Seidel down axis 0: each row relaxed from the row above it, already relaxed."""
    def step(prev, row):
        out = _relax_line(*prev, *row)
        return out, out

    _, (ra, rb) = jax.lax.scan(step, (a[0], b[0]), (a[1:], b[1:], free[1:]))
    return jnp.concatenate([a[:1], ra]), jnp.concatenate([b[:1], rb])


# The four pass directions as (to rows-first, back) views of a grid.
_DIRECTIONS = ((lambda x: x, lambda x: x), (lambda x: x[::-1], lambda x: x[::-1]),
               (lambda x: x.T, lambda x: x.T), (lambda x: x.T[::-1], lambda x: x[::-1].T))


def _relax_lines(a, b, free, limit: int):
    """Rounds of line passes in the four directions until a round changes nothing: then every
    cell satisfies all 8 of its neighbour relations (the rows' passes check the vertical and
    diagonal ones, the columns' the horizontal and diagonal ones), the Bellman–Ford fixed
    point."""
    def body(carry):
        a0, b0, _, it = carry
        a, b = a0, b0
        for fwd, back in _DIRECTIONS:
            ra, rb = _line_pass(fwd(a), fwd(b), fwd(free))
            a, b = back(ra), back(rb)
        return a, b, jnp.any((a != a0) | (b != b0)), it + 1

    carry = (a, b, jnp.bool_(True), jnp.int32(0))
    a, b, _, _ = jax.lax.while_loop(lambda c: c[2] & (c[3] < limit), body, carry)
    return a, b


def _relax_jacobi(a, b, free, limit: int, exact_at):
    """Jacobi sweeps, ``_SWEEPS_PER_CHECK`` between checks, until a check finds no change or
    the cells a walk from ``exact_at`` reads are final (:func:`distance_field`)."""
    def settled(a, b, it):
        if exact_at is None:
            return jnp.bool_(False)
        c = jnp.asarray(exact_at, jnp.int32)
        return it.astype(jnp.float32) >= _value(a[c[0], c[1]], b[c[0], c[1]]) + 2.0

    def cond(carry):
        a, b, changed, it = carry
        return changed & (it < limit) & ~settled(a, b, it)

    def body(carry):
        a, b, _, it = carry
        v_before = _value(a, b)
        for _ in range(_SWEEPS_PER_CHECK):
            a, b = _sweep(a, b, free)
        return a, b, jnp.any(_value(a, b) < v_before), it + _SWEEPS_PER_CHECK

    a, b, _, _ = jax.lax.while_loop(cond, body, (a, b, jnp.bool_(True), jnp.int32(0)))
    return a, b


def default_method() -> str:
    """Relaxation order of :func:`distance_field`: line passes on a CPU, Jacobi sweeps (whole-
    grid kernels) on an accelerator."""
    return "lines" if jax.default_backend() == "cpu" else "jacobi"


def distance_field(free: jnp.ndarray, sources: jnp.ndarray, cell_m: float = 0.1,
                   max_sweeps: int | None = None, exact_at: jnp.ndarray | None = None,
                   method: str | None = None) -> jnp.ndarray:
    """Geodesic distance (m) from the nearest source cell, for one grid.

    free:    bool [nx, ny], the navigable cells.
    sources: bool [nx, ny]; only free sources count.
    exact_at: optional i32 [2], a cell (the agent's) the caller descends from: Jacobi sweeps
        stop once every cell no farther from the sources than that cell's distance + √2 is
        exact, which is all a shortest-path walk from it reads (see below). Line passes
        converge everywhere in less time than that takes, so they ignore it.
    method: ``"jacobi"`` or ``"lines"`` (module doc; default :func:`default_method`): the
        same field wherever both converge (everywhere without ``exact_at``).
    Returns f32 [nx, ny]: metres along the 8-connected grid, 0 at sources, +inf where no source
    is reachable (and on blocked cells). ``max_sweeps`` bounds the relaxation (Jacobi sweeps,
    or rounds of line passes; default: enough for any path on the grid, nx·ny); the loop stops
    as soon as a sweep or round changes nothing.

    Why the early stop is exact: after k Jacobi sweeps every cell whose shortest path has ≤ k
    moves holds its final value, and a path of h moves is at least h cells long, so every cell
    at distance u ≤ k (cells) is final. Values only decrease from above, so once k ≥ v + 2 for
    the current value v at ``exact_at`` (in cells), its cell, the cells of a descent from it
    (u ≤ v) and their neighbours (u ≤ v + √2) are final: the walk and the distance left equal
    those on the converged field. Cells farther away may still be over-estimated. Near targets
    (a frontier a few metres off) stop after tens of sweeps instead of the hundreds a winding
    house needs to converge.
    """
    method = method or default_method()
    if method not in ("jacobi", "lines"):
        raise ValueError(f"distance_field: method {method!r}: 'jacobi' or 'lines'")
    free = jnp.asarray(free, bool)
    src = jnp.asarray(sources, bool) & free
    nx, ny = free.shape
    limit = int(max_sweeps if max_sweeps is not None else nx * ny)
    a0 = jnp.where(src, 0, _UNREACHED).astype(jnp.int32)
    b0 = jnp.zeros((nx, ny), jnp.int32)
    if method == "lines":
        a, b = _relax_lines(a0, b0, free, limit)
    else:
        a, b = _relax_jacobi(a0, b0, free, limit, exact_at)
    reached = free & (a < _UNREACHED // 2)
    return jnp.where(reached, _value(a, b) * jnp.float32(cell_m), jnp.inf)


@program(static_argnames=("cell_m", "max_sweeps", "method"))
def distance_fields(free: jnp.ndarray, sources: jnp.ndarray, cell_m: float = 0.1,
                    max_sweeps: int | None = None, method: str | None = None) -> jnp.ndarray:
    """Batched :func:`distance_field`: free [B, nx, ny] or [nx, ny] (shared by all), sources
    [B, nx, ny] → f32 [B, nx, ny] metres. One program for all B (vmap); jit-compiled per grid
    shape."""
    free = jnp.asarray(free, bool)
    sources = jnp.asarray(sources, bool)
    one = lambda f, s: distance_field(f, s, cell_m, max_sweeps, method=method)
    if free.ndim == 2:
        return jax.vmap(lambda s: one(free, s))(sources)
    return jax.vmap(one)(free, sources)


def descend(dist: jnp.ndarray, start: jnp.ndarray, cell_m: float, max_len: int):
    """Shortest path from ``start`` to the field's sources by steepest descent of ``dist``.

    dist: f32 [nx, ny] from :func:`distance_field`; start: i32 [2]; max_len: static number of
    path cells. Each move goes to the neighbour minimising dist(nb) + step — on an exact field
    that neighbour lies on a shortest path, so the walk's length equals dist(start).
    Returns (cells i32 [max_len, 2], valid bool [max_len], length f32 [] metres, reached bool []):
    cells[0] = start; the path ends at the first source (dist 0) or when stuck (start
    unreachable); entries after the end repeat the last cell with valid False.
    """
    nx, ny = dist.shape
    offs = jnp.asarray(OFFSETS)
    steps = jnp.asarray(STEP_CELLS) * jnp.float32(cell_m)

    def step(carry, _):
        c, length, done = carry
        here = dist[c[0], c[1]]
        nb = c[None, :] + offs
        inside = (nb[:, 0] >= 0) & (nb[:, 0] < nx) & (nb[:, 1] >= 0) & (nb[:, 1] < ny)
        d_nb = jnp.where(inside, dist[jnp.clip(nb[:, 0], 0, nx - 1), jnp.clip(nb[:, 1], 0, ny - 1)], jnp.inf)
        k = jnp.argmin(d_nb + steps)  # ties: the first offset, so paths are deterministic
        move = (~done) & jnp.isfinite(here) & (here > 0) & (d_nb[k] < here)
        nxt = jnp.where(move, nb[k], c)
        return (nxt, length + jnp.where(move, steps[k], 0.0), done | ~move), (nxt, move)

    start = jnp.asarray(start, jnp.int32)
    (last, length, _), (moved_cells, moved) = jax.lax.scan(
        step, (start, jnp.float32(0.0), jnp.bool_(False)), None, length=max_len - 1)
    cells = jnp.concatenate([start[None], moved_cells], 0)
    valid = jnp.concatenate([jnp.ones((1,), bool), moved], 0)
    return cells, valid, length, dist[last[0], last[1]] == 0


def grid_sources(shape: tuple[int, int], cells) -> np.ndarray:
    """Host helper: bool [nx, ny] mask with the given cells [N, 2] set (off-grid cells ignored)."""
    m = np.zeros(shape, bool)
    cells = np.asarray(cells, np.int64).reshape(-1, 2)
    ok = (cells[:, 0] >= 0) & (cells[:, 0] < shape[0]) & (cells[:, 1] >= 0) & (cells[:, 1] < shape[1])
    m[cells[ok, 0], cells[ok, 1]] = True
    return m


class HostGeodesic:
    """Host reference of :func:`distance_field` (same metric: axis moves 1 cell, diagonal
    moves √2, both endpoints free) by Dijkstra over the free cells (scipy), for one-off
    statistics and episode sampling where a compiled device field per source would not pay.
    The graph is built once per grid; each :meth:`field` call is one Dijkstra.

    free: bool [nx, ny]; cell_m: metres per cell.
    """

    def __init__(self, free: np.ndarray, cell_m: float = 0.1):
        from scipy.sparse import coo_matrix

        self.free = np.asarray(free, bool)
        self.cell_m = float(cell_m)
        nx, ny = self.free.shape
        self.index = np.full(self.free.shape, -1, np.int64)
        self.ii, self.jj = np.nonzero(self.free)
        self.index[self.ii, self.jj] = np.arange(len(self.ii))
        rows, cols, w = [], [], []
        for (di, dj), step in zip(OFFSETS, STEP_CELLS):
            b_i, b_j = self.ii + di, self.jj + dj
            ok = (b_i >= 0) & (b_i < nx) & (b_j >= 0) & (b_j < ny)
            ok[ok] = self.free[b_i[ok], b_j[ok]]
            rows.append(self.index[self.ii[ok], self.jj[ok]])
            cols.append(self.index[b_i[ok], b_j[ok]])
            w.append(np.full(int(ok.sum()), float(step)))
        n = len(self.ii)
        self.graph = coo_matrix((np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))),
                                shape=(n, n)).tocsr()

    def field(self, source_cells) -> np.ndarray:
        """f64 [nx, ny] metres to the nearest of source_cells [N, 2] (blocked or off-grid
        ones ignored), +inf where unreachable."""
        from scipy.sparse.csgraph import dijkstra

        nx, ny = self.free.shape
        src = np.asarray(source_cells, np.int64).reshape(-1, 2)
        inside = (src[:, 0] >= 0) & (src[:, 0] < nx) & (src[:, 1] >= 0) & (src[:, 1] < ny)
        src = self.index[src[inside, 0], src[inside, 1]]
        src = np.unique(src[src >= 0])
        out = np.full(self.free.shape, np.inf)
        if len(src) == 0:
            return out
        d = dijkstra(self.graph, directed=True, indices=src, min_only=True)
        out[self.ii, self.jj] = d * self.cell_m
        return out


def host_distance_m(free: np.ndarray, source_cells, cell_m: float = 0.1) -> np.ndarray:
    """One field of :class:`HostGeodesic` (builds the graph: for many fields of one grid,
    keep a HostGeodesic)."""
    return HostGeodesic(free, cell_m).field(source_cells)
