"""Geodesic fields: exact against a SciPy Dijkstra reference on the 8-connected grid."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from acejax.world.geodesic import OFFSETS, descend, distance_field, distance_fields, grid_sources
from acejax.world.navgrid import navgrid


def reference_field(free: np.ndarray, sources: np.ndarray, cell_m: float) -> np.ndarray:
    """Plain Dijkstra over the 8-connected graph of free cells (multi-source)."""
    nx, ny = free.shape
    idx = -np.ones(free.shape, np.int64)
    cells = np.argwhere(free)
    idx[free] = np.arange(len(cells))
    rows, cols, w = [], [], []
    for di, dj in OFFSETS:
        nb = cells + (di, dj)
        ok = (nb[:, 0] >= 0) & (nb[:, 0] < nx) & (nb[:, 1] >= 0) & (nb[:, 1] < ny)
        ok[ok] = free[nb[ok, 0], nb[ok, 1]]
        rows.append(np.flatnonzero(ok))
        cols.append(idx[nb[ok, 0], nb[ok, 1]])
        w.append(np.full(ok.sum(), np.hypot(di, dj) * cell_m))
    g = coo_matrix((np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))),
                   shape=(len(cells), len(cells))).tocsr()
    src = idx[sources & free]
    out = np.full(free.shape, np.inf)
    if len(src):
        d = dijkstra(g, indices=src, min_only=True)
        out[free] = d
    return out


def random_grid(rng, shape=(37, 29), p_block=0.3):
    free = rng.random(shape) > p_block
    free[:, shape[1] // 2] &= rng.random(shape[0]) > 0.8  # a wall with a few gaps
    return free


def test_matches_dijkstra_on_random_grids_batched():
    rng = np.random.default_rng(0)
    frees, srcs = [], []
    for _ in range(6):
        free = random_grid(rng)
        src = np.zeros_like(free)
        k = rng.integers(1, 4)
        src[rng.integers(0, free.shape[0], k), rng.integers(0, free.shape[1], k)] = True
        frees.append(free)
        srcs.append(src)
    out = np.asarray(distance_fields(np.stack(frees), np.stack(srcs), cell_m=0.1))
    for f, s, d in zip(frees, srcs, out):
        ref = reference_field(f, s, 0.1)
        np.testing.assert_array_equal(np.isinf(d), np.isinf(ref))
        fin = np.isfinite(ref)
        np.testing.assert_allclose(d[fin], ref[fin], atol=1e-4, rtol=0)
    assert np.isinf(out).any() and np.isfinite(out).any()


def test_shared_free_mask_and_hand_values():
    free = np.ones((5, 7), bool)
    free[2, 1:6] = False  # a bar with both ends open
    src = np.zeros((2, 5, 7), bool)
    src[0, 0, 0] = True
    src[1, 4, 6] = True
    d = np.asarray(distance_fields(free, src, cell_m=0.5))
    assert d[0, 0, 0] == 0 and d[1, 4, 6] == 0
    np.testing.assert_allclose(d[0, 1, 1], 0.5 * np.sqrt(2), atol=1e-6)
    np.testing.assert_allclose(d[0, 0, 6], 3.0, atol=1e-6)  # 6 axis moves of 0.5 m
    # (4, 0) from (0, 0): around nothing, straight down the free column j=0
    np.testing.assert_allclose(d[0, 4, 0], 2.0, atol=1e-6)
    assert np.isinf(d[0, 2, 3])  # blocked cell
    for b in range(2):
        np.testing.assert_allclose(d[b], reference_field(free, src[b], 0.5), atol=1e-4)


def test_long_paths_stay_exact(house):
    """A whole house: the longest distances carry no accumulated rounding."""
    ng = navgrid(house)
    src = grid_sources(ng.navigable.shape, [ng.start_cell])
    d = np.asarray(distance_field(jnp.asarray(ng.navigable), jnp.asarray(src), 0.1))
    ref = reference_field(ng.navigable, src, 0.1)
    fin = np.isfinite(ref)
    assert ref[fin].max() > 8.0
    np.testing.assert_allclose(d[fin], ref[fin], atol=1e-4, rtol=0)
    assert np.array_equal(np.isfinite(d), ng.reachable)


def test_descend_follows_a_shortest_path():
    rng = np.random.default_rng(3)
    free = random_grid(rng, (30, 30), 0.2)
    src = np.zeros_like(free)
    goal = tuple(np.argwhere(free)[0])
    src[goal] = True
    d = np.asarray(distance_field(jnp.asarray(free), jnp.asarray(src), 0.1))
    starts = np.argwhere(np.isfinite(d))[::37]
    f = jax.jit(jax.vmap(lambda s: descend(jnp.asarray(d), s, 0.1, 200)))
    cells, valid, length, reached = (np.asarray(x) for x in f(jnp.asarray(starts)))
    for c, v, L, r, s in zip(cells, valid, length, reached, starts):
        assert r and np.all(c[0] == s)
        path = c[v]
        assert tuple(path[-1]) == goal
        steps = np.abs(np.diff(path, axis=0))
        assert np.all(steps.max(1) == 1)  # neighbours
        assert np.all(free[path[:, 0], path[:, 1]])
        walked = 0.1 * np.where(steps.sum(1) == 2, np.sqrt(2), 1.0).sum()
        np.testing.assert_allclose(L, walked, atol=1e-5)
        np.testing.assert_allclose(L, d[tuple(s)], atol=1e-4)
    # an unreachable start stays put
    blocked = np.argwhere(np.isinf(d) & free)
    if len(blocked):
        c, v, L, r = descend(jnp.asarray(d), jnp.asarray(blocked[0]), 0.1, 10)
        assert not bool(r) and float(L) == 0.0 and int(np.asarray(v).sum()) == 1


def test_early_stop_is_exact_wherever_a_walk_from_the_cell_reads(house):
    """Jacobi sweeps with exact_at=c stop once the cells no farther than d(c) + √2 are final:
    they equal the converged field, farther cells are upper bounds, and it does stop early."""
    ng = navgrid(house)
    navigable = jnp.asarray(ng.navigable)
    src = grid_sources(ng.navigable.shape, [ng.start_cell])
    full = np.asarray(distance_field(navigable, jnp.asarray(src), 0.1))
    reach = np.argwhere(np.isfinite(full))
    near = reach[np.argsort(full[reach[:, 0], reach[:, 1]])[len(reach) // 10]]  # a close cell
    for cell in (near, reach[np.argmax(full[reach[:, 0], reach[:, 1]])]):
        part = np.asarray(distance_field(navigable, jnp.asarray(src), 0.1,
                                         exact_at=jnp.asarray(cell, jnp.int32), method="jacobi"))
        v = full[tuple(cell)]
        inside = np.isfinite(full) & (full <= v + np.sqrt(2) * 0.1 + 1e-6)
        np.testing.assert_array_equal(part[inside], full[inside])
        fin = np.isfinite(full)
        assert np.all(part[fin] >= full[fin] - 1e-6)
        walk_full = descend(jnp.asarray(full), jnp.asarray(cell), 0.1, 40)
        walk_part = descend(jnp.asarray(part), jnp.asarray(cell), 0.1, 40)
        for a, b in zip(walk_full, walk_part):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    # the near cell's field was cut short: far cells still over-estimated or unreached
    part = np.asarray(distance_field(navigable, jnp.asarray(src), 0.1,
                                     exact_at=jnp.asarray(near, jnp.int32), method="jacobi"))
    assert np.any(part[np.isfinite(full)] > full[np.isfinite(full)] + 1e-6)


def test_line_passes_and_jacobi_sweeps_give_the_same_bits(house):
    """Both relaxation orders converge to each cell's unique shortest (a, b) pair: bit-equal
    fields on random grids with walls and on a whole house, several sources each; line passes
    ignore exact_at (they converge everywhere)."""
    rng = np.random.default_rng(5)
    frees = [random_grid(rng, (41, 33)) for _ in range(4)]
    srcs = [rng.random(f.shape) < 0.01 for f in frees]
    ng = navgrid(house)
    nav = np.zeros((4,) + ng.reachable.shape, bool)
    cells = np.argwhere(ng.reachable)
    for k in range(4):
        nav[k][tuple(cells[rng.integers(len(cells), size=k + 1)].T)] = True
    for free, src in ((np.stack(frees), np.stack(srcs)), (ng.reachable, nav)):
        lines = np.asarray(distance_fields(free, src, cell_m=0.1, method="lines"))
        jacobi = np.asarray(distance_fields(free, src, cell_m=0.1, method="jacobi"))
        np.testing.assert_array_equal(lines, jacobi)
        assert np.isfinite(lines).sum() > 1000
    far = cells[np.argmax(np.asarray(distance_field(jnp.asarray(ng.reachable),
                                                   jnp.asarray(nav[0]), 0.1))[tuple(cells.T)])]
    cut = distance_field(jnp.asarray(ng.reachable), jnp.asarray(nav[0]), 0.1,
                         exact_at=jnp.asarray(cells[0], jnp.int32), method="lines")
    full = distance_fields(ng.reachable, nav[:1], cell_m=0.1, method="jacobi")[0]
    assert float(cut[tuple(far)]) == float(full[tuple(far)])
    with pytest.raises(ValueError, match="method"):
        distance_field(jnp.asarray(ng.reachable), jnp.asarray(nav[0]), 0.1, method="dijkstra")
