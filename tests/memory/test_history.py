import jax.numpy as jnp
import numpy as np

from acejax.memory import history as hist


def run(moves, capacity=4):
    h = hist.History.empty(capacity)
    for s, e in moves:
        h = hist.begin(h, jnp.array(s, jnp.float32), jnp.bool_(True))
        h = hist.append(h, jnp.array(e, jnp.float32), jnp.float32(np.hypot(*np.subtract(e, s))))
    return h


def test_append_and_recent_window_newest_first():
    h = run([((0, 0), (1, 0)), ((1, 0), (1, 2)), ((1, 2), (0, 2))])
    assert int(h.count) == 3 and float(h.path_m) == np.float32(4.0)
    start, end, mask = hist.recent(h, jnp.int32(2))
    np.testing.assert_array_equal(mask, [True, True, False, False])
    np.testing.assert_array_equal(end[:2], [[0, 2], [1, 2]])
    np.testing.assert_array_equal(start[:2], [[1, 2], [1, 0]])
    _, _, mask = hist.recent(h, jnp.int32(16))  # window longer than the history
    np.testing.assert_array_equal(mask, [True, True, True, False])


def test_ring_buffer_wraps_and_keeps_the_latest():
    moves = [((i, 0), (i + 1, 0)) for i in range(6)]
    h = run(moves, capacity=4)
    start, end, mask = hist.recent(h, jnp.int32(4))
    assert mask.all() and int(h.count) == 6
    np.testing.assert_array_equal(start[:, 0], [5, 4, 3, 2])
    np.testing.assert_array_equal(end[:, 0], [6, 5, 4, 3])
    assert float(h.path_m) == np.float32(6.0)


def test_append_without_open_decision_is_a_no_op():
    h = hist.History.empty(4)
    h = hist.begin(h, jnp.array([1.0, 1.0]), jnp.bool_(False))
    h2 = hist.append(h, jnp.array([5.0, 5.0]), jnp.float32(7.0))
    assert int(h2.count) == 0 and float(h2.path_m) == 0.0
    np.testing.assert_array_equal(h2.end, h.end)
    _, _, mask = hist.recent(h2, jnp.int32(4))
    assert not mask.any()


def test_path_accumulates_travelled_length_not_displacement():
    h = hist.History.empty(4)
    h = hist.begin(h, jnp.zeros(2), jnp.bool_(True))
    h = hist.append(h, jnp.array([1.0, 0.0]), jnp.float32(2.5))
    assert float(h.path_m) == np.float32(2.5)
    assert not bool(h.pending)
