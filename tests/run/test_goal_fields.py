"""GoalFields: the metrics' goal distance fields, computed once per (scene, goal cells)."""

import jax.numpy as jnp
import numpy as np

from acejax.run.goal_fields import GoalFields
from acejax.world.geodesic import host_distance_m


def _grids():
    free = np.ones((2, 12, 10), bool)
    free[0, 5, :8] = False  # a wall with a gap on the right
    free[1, :, 4] = False   # a wall that cuts the grid in two
    return free


def test_fields_equal_the_host_reference_and_are_computed_once():
    free = _grids()
    gf = GoalFields(jnp.asarray(free), cell_m=0.1)
    a, b, c = np.array([[0, 0]]), np.array([[11, 9], [10, 9]]), np.array([[2, 2]])
    got = gf.get([(0, a), (1, c), (0, b)])
    assert gf.computed == 3
    for f, (s, cells) in zip(got, [(0, a), (1, c), (0, b)]):
        np.testing.assert_allclose(f, host_distance_m(free[s], cells, 0.1), rtol=1e-6)
        assert not f.flags.writeable
    assert np.isinf(got[1][:, 5:]).all()  # the far side of scene 1's wall is not reached
    # the same goals again (their cells in another order), and the same goal twice in one call
    again = gf.get([(0, b[::-1]), (1, c), (1, c)])
    assert gf.computed == 3
    assert again[0] is got[2] and again[1] is again[2] is got[1]
    # a new goal beside a known one: only it is computed
    d = np.array([[7, 1]])
    gf.get([(0, a), (0, d)])
    assert gf.computed == 4


def test_the_store_keeps_the_latest_fields_within_its_budget():
    free = _grids()
    gf = GoalFields(jnp.asarray(free), cell_m=0.1, budget_bytes=2 * 4 * 12 * 10)
    assert gf.capacity == 2
    cells = [np.array([[i, 0]]) for i in range(4)]
    gf.get([(0, cells[0]), (0, cells[1])])
    gf.get([(0, cells[0])])      # cells[0] is now the latest used
    gf.get([(0, cells[2])])      # evicts cells[1]
    gf.get([(0, cells[0])])
    assert gf.computed == 3
    gf.get([(0, cells[1])])
    assert gf.computed == 4
    # a request of more goals than the store holds still gets them all
    out = gf.get([(0, c) for c in cells])
    assert len(out) == 4 and len(gf._fields) == 2
    np.testing.assert_allclose(out[3], host_distance_m(free[0], cells[3], 0.1), rtol=1e-6)
