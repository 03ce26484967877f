import jax.numpy as jnp
import numpy as np

from acejax.policy.selection import regulated_utility, select


def test_eq31_regulated_utility():
    u = regulated_utility(jnp.array([1.0, 0.8, 0.5]), jnp.array([False, True, False]),
                          jnp.array([0.5, 0.0, 1.0]), jnp.float32(0.3))
    np.testing.assert_allclose(u, [0.85, -np.inf, 0.2], rtol=1e-6)


def test_argmax_with_lowest_index_tie_break():
    idx, none = select(jnp.array([0.2, 0.7, 0.7, 0.1]), jnp.ones(4, bool))
    assert int(idx) == 1 and not bool(none)
    idx, _ = select(jnp.array([0.9, 0.7, 0.7, 0.1]), jnp.array([False, True, True, True]))
    assert int(idx) == 1  # the invalid 0.9 is skipped


def test_nothing_selectable_is_reported():
    idx, none = select(jnp.array([-np.inf, -np.inf, 3.0]), jnp.array([True, True, False]))
    assert int(idx) == -1 and bool(none)
    idx, none = select(jnp.zeros(3), jnp.zeros(3, bool))
    assert int(idx) == -1 and bool(none)


def test_nan_is_never_chosen():
    idx, none = select(jnp.array([np.nan, 0.1]), jnp.ones(2, bool))
    assert int(idx) == 1 and not bool(none)
    idx, none = select(jnp.array([np.nan]), jnp.ones(1, bool))
    assert int(idx) == -1 and bool(none)
