"""Flood fill and list component labelling against breadth-first searches."""

import jax
import jax.numpy as jnp
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from acejax.mapping import reference as ref
from acejax.mapping.connectivity import (cell_list, flood_fill, label_cell_list, pack_bits,
                                         unpack_bits)

SHAPE = (40, 70)  # 70 is not a multiple of 32: padded words
P = SHAPE[0] * SHAPE[1]  # room for every cell

fill_j = jax.jit(flood_fill)


@jax.jit
def _labels(mask):
    n = jnp.sum(mask)
    idx = jnp.nonzero(mask.reshape(-1), size=P, fill_value=mask.size)[0].astype(jnp.int32)
    used = jnp.arange(P) < n
    return idx, used, label_cell_list(idx, used, mask.shape)


def _mask(seed, density):
    return np.random.default_rng(seed).random(SHAPE) < density


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.floats(0.35, 0.85))
def test_flood_fill_equals_bfs(seed, density):
    mask = _mask(seed, density)
    rng = np.random.default_rng(seed + 1)
    s = (int(rng.integers(SHAPE[0])), int(rng.integers(SHAPE[1])))
    out = np.asarray(fill_j(jnp.asarray(mask), jnp.zeros(SHAPE, bool).at[s].set(True)))
    np.testing.assert_array_equal(out, ref.island(mask, s))


def test_flood_fill_follows_a_long_spiral():
    # a 1-cell corridor spiralling inwards: many turns, long path
    m = np.zeros(SHAPE, bool)
    top, left, bottom, right = 0, 0, SHAPE[0] - 1, SHAPE[1] - 1
    while top <= bottom and left <= right:
        m[top, left:right + 1] = True
        m[top:bottom + 1, right] = True
        m[bottom, left:right + 1] = True
        m[top + 2:bottom + 1, left] = True
        top, left, bottom, right = top + 2, left + 2, bottom - 2, right - 2
        if top <= bottom:
            m[top - 1, left] = True  # connect the next ring
    out = np.asarray(fill_j(jnp.asarray(m), jnp.zeros(SHAPE, bool).at[0, 0].set(True)))
    np.testing.assert_array_equal(out, ref.island(m, (0, 0)))
    assert out.sum() == ref.island(m, (0, 0)).sum() > 500


def test_flood_fill_of_a_blocked_seed_is_empty():
    m = np.ones(SHAPE, bool)
    m[3, 4] = False
    out = fill_j(jnp.asarray(m), jnp.zeros(SHAPE, bool).at[3, 4].set(True))
    assert not np.asarray(out).any()


def test_bit_packing_round_trips():
    m = _mask(7, 0.5)
    words = pack_bits(jnp.asarray(m))
    assert words.shape == (40, 3) and words.dtype == jnp.uint32
    np.testing.assert_array_equal(np.asarray(unpack_bits(words, 70)), m)
    assert int(words[0, 0]) == sum(1 << b for b in range(32) if m[0, b])


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.floats(0.05, 0.45))
def test_list_components_equal_bfs_components(seed, density):
    mask = _mask(seed, density)
    idx, used, lab = (np.asarray(a) for a in _labels(jnp.asarray(mask)))
    n = int(used.sum())
    assert n == mask.sum() <= P
    flat = idx[:n]
    comps = ref.components8(mask)
    assert len(np.unique(lab[:n])) == len(comps)
    pos = {int(f): k for k, f in enumerate(flat)}
    for comp in comps:
        positions = [pos[i * SHAPE[1] + j] for i, j in comp]
        # one label per component: the list position of its smallest flat index
        assert set(lab[positions].tolist()) == {min(positions)}
    assert np.all(lab[n:] == P)


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.floats(0.0, 0.3), st.sampled_from([1, 37, 300, 2800]))
def test_cell_list_is_the_first_cells_in_flat_order(seed, density, capacity):
    mask = _mask(seed, density)
    idx, count = jax.jit(cell_list, static_argnums=1)(jnp.asarray(mask), capacity)
    flat = np.flatnonzero(mask)
    assert int(count) == len(flat)
    n = min(capacity, len(flat))
    np.testing.assert_array_equal(np.asarray(idx[:n]), flat[:n])
    assert np.all(np.asarray(idx[n:]) == mask.size)
