import jax
import jax.numpy as jnp
import numpy as np

from acejax.memory import frontier_status as fs

observe = jax.jit(fs.observe)
evict = jax.jit(fs.evict_expired)


def step(status, keys, t, place=None, r=None, h=None, lifetime=20):
    keys = jnp.asarray(keys, jnp.int32)
    m = keys.shape[0]
    place = jnp.zeros(m, jnp.int32) if place is None else jnp.asarray(place, jnp.int32)
    r = jnp.zeros(m) if r is None else jnp.asarray(r, jnp.float32)
    h = jnp.zeros(m) if h is None else jnp.asarray(h, jnp.float32)
    status = evict(status, jnp.int32(t), jnp.int32(lifetime))
    return observe(status, keys, place, r, h, jnp.int32(t))


def entry(status, key):
    found, idx = fs.lookup(status, jnp.array([key], jnp.int32))
    return bool(found[0]), int(idx[0])


def test_insert_on_first_appearance_and_first_index_wins():
    s = fs.FrontierStatus.empty(8)
    s, look = step(s, [7, 9, 7, -1], 0, place=[3, 4, 5, 6], r=[0.1, 0.2, 0.3, 0.4],
                   h=[0.5, 0.6, 0.7, 0.8])
    np.testing.assert_array_equal(look.inserted, [True, True, False, False])
    np.testing.assert_array_equal(look.known, [False, False, False, False])
    np.testing.assert_array_equal(look.stored, [True, True, True, False])
    # Frontier 2 shares key 7 with frontier 0: it gets frontier 0's ℓ; r, h cached from 0.
    np.testing.assert_array_equal(look.place, [3, 4, 3, 6])
    assert int(s.valid.sum()) == 2 and int(s.overflow) == 0
    _, i7 = entry(s, 7)
    assert int(s.place[i7]) == 3 and float(s.r[i7]) == np.float32(0.1)
    assert float(s.h[i7]) == np.float32(0.5)
    # Free entries are taken lowest first, in frontier order.
    np.testing.assert_array_equal(s.key[:3], [7, 9, -1])


def test_later_lookup_keeps_first_place_type_and_refreshes_scores():
    s = fs.FrontierStatus.empty(8)
    s, _ = step(s, [7], 0, place=[3], r=[0.1])
    s, look = step(s, [5, 7], 4, place=[1, 9], r=[0.0, 0.9])
    np.testing.assert_array_equal(look.known, [False, True])
    np.testing.assert_array_equal(look.place, [1, 3])  # ℓ^c from the first appearance
    _, i7 = entry(s, 7)
    assert int(s.last_seen[i7]) == 4 and float(s.r[i7]) == np.float32(0.9)


def test_lifetime_eviction_unseen_20_steps_and_survival_when_seen_again():
    s = fs.FrontierStatus.empty(8)
    s, _ = step(s, [1, 2], 0)
    s, _ = step(s, [2, -1], 15)  # key 2 seen again at 15
    s, _ = step(s, [-1, -1], 20)
    assert entry(s, 1)[0] and entry(s, 2)[0]  # 20 steps since 0: not yet more than 20
    s, _ = step(s, [-1, -1], 21)
    assert not entry(s, 1)[0] and entry(s, 2)[0]
    assert int(s.evicted) == 1
    s, _ = step(s, [-1, -1], 35)
    assert entry(s, 2)[0]
    s, _ = step(s, [-1, -1], 36)
    assert not entry(s, 2)[0] and int(s.evicted) == 2 and not bool(s.valid.any())


def test_evicted_key_returns_fresh_with_new_place_and_zero_stale():
    s = fs.FrontierStatus.empty(4)
    s, _ = step(s, [3], 0, place=[2])
    s = fs.set_pending(s, jnp.int32(3))
    s = fs.stale_update(s, jnp.bool_(False))
    s, look = step(s, [3], 30, place=[5])
    np.testing.assert_array_equal(look.inserted, [True])
    np.testing.assert_array_equal(look.place, [5])
    np.testing.assert_array_equal(look.stale, [0])


def test_overflow_is_counted_and_unstored_frontiers_fall_back():
    s = fs.FrontierStatus.empty(2)
    s, look = step(s, [10, 11, 12], 0, place=[1, 2, 4])
    np.testing.assert_array_equal(look.inserted, [True, True, False])
    np.testing.assert_array_equal(look.stored, [True, True, False])
    np.testing.assert_array_equal(look.place, [1, 2, 4])
    np.testing.assert_array_equal(look.stale, [0, 0, 0])
    assert int(s.overflow) == 1
    s, _ = step(s, [12, 12], 1)  # still full: one more miss (one key, counted once)
    assert int(s.overflow) == 2


def test_stale_update_eq17_with_pending_key():
    s = fs.FrontierStatus.empty(4)
    s, _ = step(s, [5, 6], 0)
    s = fs.set_pending(s, jnp.int32(5))
    s = fs.stale_update(s, jnp.bool_(False))  # no decisive evidence: z + 1
    assert int(s.pending) == fs.NO_KEY
    s = fs.set_pending(s, jnp.int32(5))
    s = fs.stale_update(s, jnp.bool_(False))
    _, i5 = entry(s, 5)
    _, i6 = entry(s, 6)
    assert int(s.stale[i5]) == 2 and int(s.stale[i6]) == 0
    s = fs.set_pending(s, jnp.int32(5))
    s = fs.stale_update(s, jnp.bool_(True))  # decisive evidence: z = 0
    assert int(s.stale[i5]) == 0
    # c⋆ = ∅: nothing changes.
    before = np.asarray(s.stale)
    s = fs.stale_update(s, jnp.bool_(False))
    np.testing.assert_array_equal(s.stale, before)
    _, look = step(s, [5], 1)
    np.testing.assert_array_equal(look.stale, [0])


def test_place_type_needed_marks_only_new_first_keys():
    s = fs.FrontierStatus.empty(8)
    s, _ = step(s, [1], 0)
    need = fs.place_type_needed(s, jnp.array([1, 2, 2, -1]), jnp.int32(5), jnp.int32(20))
    np.testing.assert_array_equal(need, [False, True, False, False])
    need = fs.place_type_needed(s, jnp.array([1]), jnp.int32(21), jnp.int32(20))
    np.testing.assert_array_equal(need, [True])  # expired by then


def test_batched_empty_and_vmapped_observe():
    s = fs.FrontierStatus.empty(4, batch=3)
    assert s.key.shape == (3, 4) and s.pending.shape == (3,)
    keys = jnp.array([[1, 2], [3, 3], [-1, 4]], jnp.int32)
    z = jnp.zeros((3, 2))
    s2, look = jax.jit(jax.vmap(fs.observe))(s, keys, jnp.zeros((3, 2), jnp.int32), z, z,
                                    jnp.zeros(3, jnp.int32))
    np.testing.assert_array_equal(s2.valid.sum(axis=1), [2, 1, 1])
    np.testing.assert_array_equal(look.inserted, [[True, True], [True, False], [False, True]])
