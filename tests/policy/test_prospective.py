import jax.numpy as jnp
import numpy as np

from acejax.policy.prospective import base_utility


def u(r, h, alpha=1.6, gamma=2.0, ahs=True):
    return np.asarray(base_utility(jnp.asarray(r, jnp.float32), jnp.asarray(h, jnp.float32),
                                   jnp.float32(alpha), jnp.float32(gamma), jnp.bool_(ahs)))


def test_eq20_hand_values():
    # 1.6·0.5 + 0.5²·0.8 = 1.0; 1.6·0.2 + 0.8²·0.5 = 0.64; r = 0 → h; r = 1 → α.
    np.testing.assert_allclose(u([0.5, 0.2, 0.0, 1.0], [0.8, 0.5, 0.7, 0.9]),
                               [1.0, 0.64, 0.7, 1.6], rtol=1e-6)


def test_gamma_and_alpha_shape_the_tradeoff():
    np.testing.assert_allclose(u([0.5], [0.8], gamma=1.0), [0.8 + 0.4], rtol=1e-6)
    np.testing.assert_allclose(u([1.0], [0.9], gamma=0.0), [1.6 + 0.9], rtol=1e-6)  # 0^0 = 1
    np.testing.assert_allclose(u([0.3], [0.6], alpha=0.0), [0.49 * 0.6], rtol=1e-6)


def test_ahs_off_drops_h():
    np.testing.assert_allclose(u([0.5, 0.0], [0.8, 1.0], ahs=False), [0.8, 0.0], rtol=1e-6)
