import math

import jax
import jax.numpy as jnp
import numpy as np

from acejax.run.navigate import heading, max_moves_for, walk
from acejax.world.geodesic import distance_field


def _field(free: np.ndarray, target: tuple[int, int], cell_m: float) -> np.ndarray:
    sources = np.zeros_like(free)
    sources[target] = True
    return np.asarray(distance_field(jnp.asarray(free), jnp.asarray(sources), cell_m))


def test_walk_follows_shortest_path_up_to_step_length():
    free = np.ones((30, 20), bool)
    free[10, 0:15] = False  # a wall with a gap at the top
    dist = _field(free, (20, 2), 0.1)
    end, walked = walk(jnp.asarray(dist, jnp.float32), jnp.array([2, 2]), 0.1, jnp.float32(1.0),
                       max_moves_for(1.0, 0.1))
    end = np.asarray(end)
    assert float(walked) <= 1.0 + 1e-6 and float(walked) > 0.85
    # Geodesic progress equals the path walked: the walk is on a shortest path.
    assert math.isclose(dist[2, 2] - dist[end[0], end[1]], float(walked), rel_tol=1e-5)


def test_walk_stops_at_target_and_when_unreachable():
    free = np.ones((12, 12), bool)
    dist = _field(free, (5, 5), 0.1)
    end, walked = walk(jnp.asarray(dist, jnp.float32), jnp.array([5, 3]), 0.1, jnp.float32(1.0), 10)
    np.testing.assert_array_equal(end, [5, 5])
    assert math.isclose(float(walked), 0.2, rel_tol=1e-6)
    inf = jnp.full((12, 12), jnp.inf)
    end, walked = walk(inf, jnp.array([3, 3]), 0.1, jnp.float32(1.0), 10)
    np.testing.assert_array_equal(end, [3, 3])
    assert float(walked) == 0.0


def test_walk_vmaps():
    free = np.ones((15, 15), bool)
    dist = jnp.asarray(_field(free, (14, 14), 0.1), jnp.float32)
    cells = jnp.array([[0, 0], [14, 0], [7, 7]])
    f = jax.vmap(lambda c, s: walk(dist, c, 0.1, s, 10))
    ends, walked = f(cells, jnp.array([1.0, 0.5, 1.0], jnp.float32))
    for k in range(3):
        e, w = walk(dist, cells[k], 0.1, jnp.array([1.0, 0.5, 1.0], jnp.float32)[k], 10)
        np.testing.assert_array_equal(ends[k], e)
        assert float(walked[k]) == float(w)


def test_heading():
    assert math.isclose(float(heading(jnp.array([0.0, 0.0]), jnp.array([0.0, 1.0]), 0.3)), math.pi / 2, abs_tol=1e-6)
    assert float(heading(jnp.array([1.0, 1.0]), jnp.array([1.0, 1.0]), jnp.float32(0.3))) == np.float32(0.3)
