"""Snapshot memory S_t: greedy set cover of the observed objects with fixed capacity."""

import jax
import jax.numpy as jnp
import numpy as np

from acejax.memory.objects import ObjectMemory
from acejax.memory import snapshots as S
from acejax.memory.snapshots import SnapshotMemory

greedy_cover = jax.jit(S.greedy_cover, static_argnames="capacity")
update = jax.jit(S.update)
view_objects = jax.jit(S.view_objects, static_argnames="n_objects")


def sets(rows, L):
    a = np.zeros((len(rows), L), bool)
    for i, r in enumerate(rows):
        a[i, list(r)] = True
    return jnp.asarray(a)


def test_greedy_cover_by_hand():
    # U = 0..5. Greedy: S3 covers 4 new; then S0, S1, S2 each add one; ties go to the lower
    # index, so S0 ({0}) then S1 ({5}); S2 adds nothing and is not chosen.
    s = sets([{0, 1, 2}, {3, 4, 5}, {0, 3}, {1, 2, 3, 4}], 6)
    chosen, assigned, order = greedy_cover(s, jnp.zeros((4, 6)), jnp.ones(4, bool), 4)
    assert np.asarray(chosen).tolist() == [True, True, False, True]
    assert np.asarray(order).tolist() == [1, 2, 4, 0]
    a = np.asarray(assigned)
    assert a[3].nonzero()[0].tolist() == [1, 2, 3, 4]
    assert a[0].nonzero()[0].tolist() == [0] and a[1].nonzero()[0].tolist() == [5]
    assert np.all(a.sum(0) == 1)  # every object has exactly one representative


def test_weights_break_ties_and_capacity_limits():
    s = sets([{0, 1}, {0, 1}, {2}], 3)
    w = jnp.array([[0.01, 0.01, 0.0], [0.2, 0.3, 0.0], [0.0, 0.0, 0.5]])
    chosen, assigned, _ = greedy_cover(s, w, jnp.ones(3, bool), 1)
    # one pick allowed: the view showing 0 and 1 larger wins; object 2 stays uncovered
    assert np.asarray(chosen).tolist() == [False, True, False]
    chosen, _, _ = greedy_cover(s, w, jnp.array([True, False, True]), 3)
    assert np.asarray(chosen).tolist() == [True, False, True]  # invalid candidates never picked


def test_view_objects_keeps_the_largest_share():
    assigned = jnp.array([[2, 2, -1], [0, -1, -1]])
    area = jnp.array([[0.1, 0.3, 0.9], [0.05, 0.0, 0.0]])
    sees, weight = view_objects(assigned, area, n_objects=4)
    assert np.asarray(sees).tolist() == [[False, False, True, False], [True, False, False, False]]
    np.testing.assert_allclose(np.asarray(weight), [[0, 0, 0.3, 0], [0.05, 0, 0, 0]])


def objects(n, L=8):
    m = ObjectMemory.empty(L)
    return ObjectMemory(**{**m.__dict__, "valid": jnp.arange(L) < n})


def test_update_covers_stored_and_new_views():
    L, K = 8, 3
    snap = SnapshotMemory.empty(K, L)
    obj = objects(5, L)
    # step 0: two views; view 1 shows everything view 0 shows and more
    assigned = jnp.array([[0, 1, -1], [0, 1, 2]])
    area = jnp.full((2, 3), 0.1)
    xy = jnp.array([[0.0, 0.0], [1.0, 0.0]])
    T = jnp.broadcast_to(jnp.eye(4), (2, 4, 4))
    snap = update(snap, obj, assigned, area, xy, jnp.array([0.0, 1.0]), T, 0)
    assert np.asarray(snap.valid).tolist() == [True, False, False]
    np.testing.assert_allclose(np.asarray(snap.xy[0]), [1.0, 0.0])
    assert np.asarray(snap.assigned[0]).nonzero()[0].tolist() == [0, 1, 2]
    # step 1: a view of the same objects (stored snapshot kept: ties go to stored ones) and a
    # view of new objects 3, 4
    assigned = jnp.array([[0, 1, 2], [3, 4, -1]])
    snap = update(snap, obj, assigned, area, jnp.array([[5.0, 0.0], [6.0, 0.0]]),
                  jnp.array([0.5, 1.5]), T, 1)
    assert np.asarray(snap.valid).tolist() == [True, True, False]
    np.testing.assert_allclose(np.asarray(snap.xy[:2]), [[1.0, 0.0], [6.0, 0.0]])
    assert np.asarray(snap.step[:2]).tolist() == [0, 1]
    a = np.asarray(snap.assigned)
    assert a[1].nonzero()[0].tolist() == [3, 4] and np.all(a[:, :5].sum(0) == 1)
    assert int(snap.uncovered) == 0 and int(snap.overflow) == 0


def test_capacity_overflow_and_invalid_objects():
    L = 6
    snap = SnapshotMemory.empty(2, L)
    obj = objects(5, L)  # object 5 is not a valid memory entry
    assigned = jnp.array([[0], [1], [2], [5]])
    area = jnp.full((4, 1), 0.1)
    snap = update(snap, obj, assigned, area, jnp.zeros((4, 2)), jnp.zeros(4),
                  jnp.broadcast_to(jnp.eye(4), (4, 4, 4)), 0)
    assert int(jnp.sum(snap.valid)) == 2
    assert int(snap.uncovered) == 1 and int(snap.overflow) == 1  # object 2 left out
    assert not np.any(np.asarray(snap.sees)[:, 5])


def test_vmapped_update():
    L, K = 6, 2
    obj = ObjectMemory(**{**ObjectMemory.empty(L, batch=2).__dict__,
                          "valid": jnp.ones((2, L), bool)})
    snap = SnapshotMemory.empty(K, L, batch=2)
    assigned = jnp.array([[[0, 1], [2, -1]], [[3, -1], [3, 4]]])
    area = jnp.full((2, 2, 2), 0.2)
    T = jnp.broadcast_to(jnp.eye(4), (2, 2, 4, 4))
    out = jax.jit(jax.vmap(S.update, in_axes=(0, 0, 0, 0, 0, 0, 0, None)))(
        snap, obj, assigned, area, jnp.zeros((2, 2, 2)), jnp.zeros((2, 2)), T, 0)
    for s in range(2):
        one = update(jax.tree_util.tree_map(lambda a: a[s], snap),
                     jax.tree_util.tree_map(lambda a: a[s], obj), assigned[s], area[s],
                     jnp.zeros((2, 2)), jnp.zeros(2), T[s], 0)
        for a, b in zip(jax.tree_util.tree_leaves(one),
                        jax.tree_util.tree_leaves(jax.tree_util.tree_map(lambda a: a[s], out))):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
