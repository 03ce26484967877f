"""Evidential visual points: cell + point -> pixel (Eq. 12) -> world point (Eq. 13)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from acejax.perception.regions import cell_point_to_image
from acejax.perception.visual_points import (cell_point_to_uv, pixel_to_world, uv_to_pixel,
                                             visual_point_world)
from acejax.render.box import render_boxes
from acejax.render.camera import intrinsics
from acejax.render.types import pack_scenes

from . import sim_helpers as H


def test_cell_point_matches_regions_and_eq12_by_hand():
    rng = np.random.default_rng(0)
    cells = rng.integers(0, 9, 50)
    pts = rng.uniform(0, 1, (50, 2))
    uv = np.asarray(cell_point_to_uv(jnp.asarray(cells), jnp.asarray(pts)))
    ru, rv = cell_point_to_image(cells, pts[:, 0], pts[:, 1])
    np.testing.assert_allclose(uv, np.stack([ru, rv], 1), atol=1e-6)
    # cell 5 = row 1, col 2; point (0.5, 0.25) -> u = 2.5/3, v = 1.25/3
    uv = cell_point_to_uv(jnp.int32(5), jnp.array([0.5, 0.25]))
    np.testing.assert_allclose(np.asarray(uv), [2.5 / 3, 1.25 / 3], atol=1e-7)
    # Eq. 12 on a 128 x 96 image: (u (W-1), v (H-1))
    px = uv_to_pixel(jnp.array([[0.0, 0.0], [1.0, 1.0], [0.5, 0.25]]), 128, 96)
    np.testing.assert_allclose(np.asarray(px), [[0, 0], [127, 95], [63.5, 23.75]])


def test_missing_depth_is_invalid_and_shapes_batch():
    depth = jnp.zeros((2, 3, 8, 8)).at[:, :, 4, 4].set(2.0)
    K = jnp.broadcast_to(intrinsics(8, 8, 90.0), (2, 3, 3, 3))
    T = jnp.broadcast_to(jnp.eye(4), (2, 3, 4, 4))
    pix = jnp.array([[[4.0, 4.0], [0.0, 0.0], [4.4, 3.6]]] * 2)
    world, valid = pixel_to_world(pix, depth, K, T)
    assert world.shape == (2, 3, 3)
    assert np.asarray(valid).tolist() == [[True, False, True]] * 2
    # pixel (4, 4) at depth 2 with principal point 3.5: x = (4 - 3.5) / f * 2
    f = 4.0  # 8 px, 90 degrees
    np.testing.assert_allclose(np.asarray(world[0, 0]), [0.5 / f * 2, 0.5 / f * 2, 2.0],
                               atol=1e-6)
    assert np.all(np.asarray(world[0, 1]) == 0)


def _on_surface(p, lo, hi, tol):
    """Point p lies on the surface of one of the boxes lo..hi [n, 3] (within tol)."""
    inside = np.all((p >= lo - tol) & (p <= hi + tol), axis=1)
    near_face = np.min(np.minimum(np.abs(p - lo), np.abs(p - hi)), axis=1) <= tol
    return bool(np.any(inside & near_face))


@pytest.mark.parametrize("category", ["sofa", "bed", "refrigerator"])
def test_back_projection_lands_on_the_object_surface(category):
    """Visual points (cell + point) at pixels of an object back-project onto its boxes."""
    house = H.house()
    obj = H.objects_of(category)[0]
    W = 96
    keys = [H.look_at(obj.id, k, size=W) for k in range(4)]  # 4 views: one shared program
    T = jnp.asarray(np.stack([k.T_c2w() for k in keys]))
    K = intrinsics(W, W, 120.0)
    obs = render_boxes(pack_scenes([house.boxes]), jnp.zeros(1, jnp.int32), T[None], K, W, W)
    inst, depth = np.asarray(obs.instance[0]), obs.depth[0]
    rng = np.random.default_rng(1)
    cells, points, views, pix = [], [], [], []
    for v in range(4):
        ys, xs = np.nonzero(inst[v] == obj.id)
        assert len(xs) > 0
        for i in rng.choice(len(xs), 8):
            u, vv = xs[i] / (W - 1), ys[i] / (W - 1)  # the VLM's normalised point
            row, col = min(int(vv * 3), 2), min(int(u * 3), 2)
            cells.append(row * 3 + col)
            points.append((u * 3 - col, vv * 3 - row))
            views.append(v)
            pix.append((xs[i], ys[i]))
    views = np.array(views)
    world, valid, pixel = jax.jit(visual_point_world)(
        jnp.asarray(cells), jnp.asarray(points, jnp.float32), depth[views],
        jnp.broadcast_to(K, (len(views), 3, 3)), T[views])
    assert np.all(np.asarray(valid))
    np.testing.assert_allclose(np.asarray(pixel), np.asarray(pix, np.float32), atol=1e-3)
    b = house.boxes
    ids = list(obj.box_ids)
    lo, hi = b.lo[ids].astype(np.float64), b.hi[ids].astype(np.float64)
    for p in np.asarray(world, np.float64):
        assert _on_surface(p, lo, hi, tol=2e-3), p
