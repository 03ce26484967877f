import itertools

import jax.numpy as jnp
import numpy as np

from acejax.render.shading import AMBIENT, FALLOFF_PER_M, LIGHT_DIR, shade


def test_hand_computed_value_and_black_background():
    base = jnp.array([[200, 100, 50], [200, 100, 50]], jnp.uint8)
    n = jnp.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    out = shade(base, n, jnp.array([0.0, 5.0]), jnp.array([True, False]))
    light = AMBIENT + (1 - AMBIENT) * (0.5 + 0.5 * LIGHT_DIR[2])
    np.testing.assert_array_equal(out[0], np.round(np.array([200, 100, 50]) * light))
    np.testing.assert_array_equal(out[1], [0, 0, 0])


def test_six_box_faces_differ_and_distance_darkens():
    faces = np.array([s * np.eye(3)[a] for a, s in itertools.product(range(3), (1, -1))])
    grey = jnp.full((6, 3), 200, jnp.uint8)
    out = np.asarray(shade(grey, jnp.asarray(faces), jnp.ones(6), jnp.ones(6, bool)))[:, 0]
    assert len(set(out.tolist())) == 6
    near_far = shade(grey[:2], jnp.asarray(faces[:2] * 0 + faces[4]), jnp.array([1.0, 8.0]),
                     jnp.ones(2, bool))
    assert int(near_far[0, 0]) > int(near_far[1, 0])
    ratio = (1 + FALLOFF_PER_M * 1.0) / (1 + FALLOFF_PER_M * 8.0)
    assert abs(int(near_far[1, 0]) - int(near_far[0, 0]) * ratio) <= 1.0
