"""The facing statistic of the simulated VLM equals the whole-image formula bit for bit."""

import numpy as np

from acejax.perception.simulated.seeing import _facing


def _whole_image(instance, depth, K):
    """Reference: |cos| from back-projected neighbours, computed over the whole image."""
    h, w = depth.shape
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float64)
    z = depth.astype(np.float64)
    P = np.stack([(xs - K[0, 2]) * z / K[0, 0], (ys - K[1, 2]) * z / K[1, 1], z], -1)
    du = P[:-1, 1:] - P[:-1, :-1]
    dv = P[1:, :-1] - P[:-1, :-1]
    n = np.cross(du, dv)
    ray = P[:-1, :-1]
    cos = np.abs(np.sum(n * ray, -1)) / np.maximum(
        np.linalg.norm(n, axis=-1) * np.linalg.norm(ray, axis=-1), 1e-12)
    same = ((instance[:-1, :-1] >= 0) & (instance[:-1, 1:] == instance[:-1, :-1])
            & (instance[1:, :-1] == instance[:-1, :-1]) & (z[:-1, :-1] > 0))
    out = np.full((h, w), np.nan)
    out[:-1, :-1] = np.where(same, cos, np.nan)
    return out


def test_facing_matches_the_whole_image_formula_exactly():
    rng = np.random.default_rng(0)
    K = np.array([[61.0, 0, 47.5], [0, 59.0, 31.5], [0, 0, 1]])
    for _ in range(50):
        blocks = rng.integers(-1, 4, (6, 8)).repeat(11, 0).repeat(12, 1)[:64, :96]
        noise = rng.integers(-1, 5, blocks.shape)
        inst = np.where(rng.random(blocks.shape) < 0.1, noise, blocks).astype(np.int32)
        depth = (rng.random(blocks.shape) * 6).astype(np.float32)
        depth[rng.random(blocks.shape) < 0.05] = 0.0
        np.testing.assert_array_equal(_facing(inst, depth, K), _whole_image(inst, depth, K))
