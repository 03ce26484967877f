import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from acejax.config import ACEConfig, MapConfig
from acejax.memory.frontier_keys import (NO_KEY, decode_key, encode_key, frontier_keys,
                                         quantize_direction, quantize_position)
from acejax.policy.params import ACEParams

P = ACEParams.from_config(ACEConfig())  # 0.5 m position bins, 30° direction bins


def keys(centroids, directions, params=P):
    c = jnp.asarray(centroids, jnp.float32)
    d = jnp.asarray(directions, jnp.float32)
    return np.asarray(frontier_keys(c, d, jnp.ones(c.shape[0], bool), params.pos_bin_m,
                                    params.dir_bin_deg, params.dir_bins))


def unit(deg):
    return [math.cos(math.radians(deg)), math.sin(math.radians(deg))]


def test_bin_sizes_come_from_map_voxels():
    assert float(P.pos_bin_m) == pytest.approx(0.5)
    assert int(P.dir_bins) == 12
    coarse = ACEParams.from_config(ACEConfig(pos_bin_voxels=5), MapConfig(voxel_m=0.2))
    assert float(coarse.pos_bin_m) == pytest.approx(1.0)


def test_centroid_moved_within_a_bin_keeps_its_key_and_across_changes_it():
    k = keys([[1.02, 2.01], [1.48, 2.49], [1.51, 2.01], [1.02, 1.99]], [unit(10)] * 4)
    assert k[0] == k[1]  # both in x-bin 2, y-bin 4
    assert k[0] != k[2]  # crossed x = 1.5
    assert k[0] != k[3]  # crossed y = 2.0


def test_negative_coordinates_use_floor_bins():
    b = np.asarray(quantize_position(jnp.array([[-0.01, 0.01], [-0.5, -0.51]]), P.pos_bin_m))
    np.testing.assert_array_equal(b, [[-1, 0], [-1, -2]])


def test_direction_bins_and_wrap_at_360():
    deg = jnp.array([0.0, 29.9, 30.1, 359.5, 0.5, -10.0, 350.0, 370.0, 10.0, 180.0])
    d = jnp.stack([jnp.cos(jnp.radians(deg)), jnp.sin(jnp.radians(deg))], -1)
    b = np.asarray(quantize_direction(d, P.dir_bin_deg, P.dir_bins))
    np.testing.assert_array_equal(b, [0, 0, 1, 11, 0, 11, 11, 0, 0, 6])
    # A heading a hair below 360° rounds to 360.0 in float32 and wraps to bin 0, never 12.
    # A zero vector has heading 0°.
    edge = quantize_direction(jnp.array([[1.0, -1e-9], [1.0, -1e-6], [0.0, 0.0]]),
                              P.dir_bin_deg, P.dir_bins)
    np.testing.assert_array_equal(edge, [0, 11, 0])
    # Keys: direction length does not matter; 370° and 10° share the key.
    k = keys([[0.2, 0.2]] * 3, [unit(370), [5 * x for x in unit(10)], unit(40)])
    assert k[0] == k[1] != k[2]


def test_uneven_direction_bins():
    p = ACEParams.from_config(ACEConfig(dir_bin_deg=7.0))
    assert int(p.dir_bins) == 52  # 51 full bins and a 3° one at [357°, 360°)
    d = jnp.array([unit(358.0), unit(356.0), unit(0.2)])
    np.testing.assert_array_equal(quantize_direction(d, p.dir_bin_deg, p.dir_bins), [51, 50, 0])


def test_encode_decode_roundtrip_and_invalid_rows():
    pos = jnp.array([[0, 0], [-3, 7], [2047, -2048]], jnp.int32)
    k = encode_key(pos, jnp.array([0, 11, 127], jnp.int32))
    assert (np.asarray(k) >= 0).all() and len(set(np.asarray(k).tolist())) == 3
    ix, iy, kd = decode_key(k)
    np.testing.assert_array_equal(ix, [0, -3, 2047])
    np.testing.assert_array_equal(iy, [0, 7, -2048])
    np.testing.assert_array_equal(kd, [0, 11, 127])
    c = jnp.zeros((2, 2))
    out = frontier_keys(c, c + 1.0, jnp.array([True, False]), P.pos_bin_m, P.dir_bin_deg,
                        P.dir_bins)
    assert int(out[1]) == NO_KEY and int(out[0]) >= 0


def test_keys_under_vmap_with_per_slot_bins():
    p = ACEParams.from_configs([ACEConfig(), ACEConfig(pos_bin_voxels=10, dir_bin_deg=90.0)])
    c = jnp.array([[[0.7, 0.2]], [[0.7, 0.2]]])
    d = jnp.array([[unit(100)], [unit(100)]])
    k = jax.vmap(frontier_keys)(c, d, jnp.ones((2, 1), bool), p.pos_bin_m, p.dir_bin_deg,
                                p.dir_bins)
    ix, iy, kd = decode_key(k[:, 0])
    np.testing.assert_array_equal(ix, [1, 0])
    np.testing.assert_array_equal(kd, [3, 1])
