import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from acejax.render import camera
from acejax.render.box import render_boxes, render_boxes_reference
from acejax.render.types import pack_scenes
from acejax.world.types import BoxSet

from .scenes import INSTANCES, POSES, shifted, two_rooms

W, H = 40, 30  # not a multiple of the tile side: exercises the padded tiles
K = camera.intrinsics(W, H, 120.0)


def poses_c2w(poses, views=2, tilt=-30.0):
    yaws = camera.panorama_yaws(jnp.asarray(poses[:, 2]), views)
    xy = jnp.broadcast_to(jnp.asarray(poses[:, None, :2]), yaws.shape + (2,))
    return camera.camera_pose(xy, yaws, 1.5, tilt)


@pytest.fixture(scope="module")
def rooms():
    return pack_scenes([two_rooms()])


@pytest.fixture(scope="module")
def reference(rooms):
    T = poses_c2w(POSES)
    return T, render_boxes_reference(rooms, jnp.zeros(len(POSES), jnp.int32), T, K, W, H)


def numpy_cast(boxes: BoxSet, T, K, width, height):
    """Plain float64 NumPy ray caster: z-depth [H, W] (0: none) and box index [H, W] (-1)."""
    T, K = np.asarray(T, np.float64), np.asarray(K, np.float64)
    v, u = np.mgrid[0:height, 0:width].astype(np.float64)
    d = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1)
    d = d @ T[:3, :3].T
    o = T[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (boxes.lo.astype(np.float64) - o) / d[..., None, :]
        t2 = (boxes.hi.astype(np.float64) - o) / d[..., None, :]
    tn = np.nanmax(np.minimum(t1, t2), -1)
    tf = np.nanmin(np.maximum(t1, t2), -1)
    t = np.where(tn > 1e-4, tn, tf)
    t = np.where((tf >= tn) & (tf > 1e-4), t, np.inf)
    idx = np.argmin(t, -1)
    best = np.min(t, -1)
    hit = np.isfinite(best)
    return np.where(hit, best, 0.0), np.where(hit, idx, -1)


def test_depth_and_instances_of_a_box_before_a_wall_hand_computed():
    # Camera at the origin facing +x (tilt 0): camera x = -world y, camera y = -world z.
    boxes = BoxSet(lo=np.array([[3.0, -50, -50], [2.0, -0.5, -0.25]], np.float32),
                   hi=np.array([[3.2, 50, 50], [2.5, 0.5, 0.25]], np.float32),
                   instance=np.array([7, 9], np.int32), rgb=np.full((2, 3), 200, np.uint8))
    scene = pack_scenes([boxes])
    Kh = camera.intrinsics(33, 33, 90.0)  # f = 16.5, principal point (16, 16)
    T = camera.camera_pose(jnp.zeros((1, 1, 2)), jnp.zeros((1, 1)), 0.0, 0.0)
    # The front face x = 2 spans |u - 16| <= 16.5 * 0.5 / 2 and |v - 16| <= 16.5 * 0.25 / 2.
    expect_depth = np.full((33, 33), 3.0, np.float32)
    expect_inst = np.full((33, 33), 7, np.int32)
    expect_depth[14:19, 12:21] = 2.0
    expect_inst[14:19, 12:21] = 9
    for obs in (render_boxes(scene, jnp.zeros(1, jnp.int32), T, Kh, 33, 33, capacity=1),
                render_boxes_reference(scene, jnp.zeros(1, jnp.int32), T, Kh, 33, 33)):
        np.testing.assert_allclose(obs.depth[0, 0], expect_depth, rtol=1e-6)
        np.testing.assert_array_equal(obs.instance[0, 0], expect_inst)


def test_reference_matches_float64_numpy_caster(rooms, reference):
    T, ref = reference
    boxes = two_rooms()
    for i in range(2):
        depth, idx = numpy_cast(boxes, T[i, 0], K, W, H)
        inst = np.where(idx >= 0, boxes.instance[np.maximum(idx, 0)], -1)
        hit = depth > 0
        assert hit.mean() > 0.99
        np.testing.assert_allclose(np.asarray(ref.depth[i, 0]), depth, rtol=1e-4, atol=1e-5)
        assert np.mean(np.asarray(ref.instance[i, 0]) == inst) >= 0.995


@pytest.mark.parametrize("tile,capacity", [(16, 32), (8, 2)])
def test_tiled_renderer_equals_brute_force(rooms, reference, tile, capacity):
    # capacity=2 overflows most tiles, so the exact re-render of overflowing tiles is covered.
    T, ref = reference
    obs = render_boxes(rooms, jnp.zeros(len(POSES), jnp.int32), T, K, W, H, tile=tile,
                       capacity=capacity, overflow_batch=3)
    np.testing.assert_allclose(obs.depth, ref.depth, rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(obs.instance, ref.instance)
    np.testing.assert_array_equal(obs.rgb, ref.rgb)
    seen = set(np.unique(np.asarray(obs.instance)).tolist())
    assert {INSTANCES["table"], INSTANCES["cup"], INSTANCES["bed"], INSTANCES["wall"]} <= seen


def test_without_colour_depth_and_instance_are_the_same(rooms, reference):
    T, _ = reference
    idx = jnp.zeros(len(POSES), jnp.int32)
    full = render_boxes(rooms, idx, T, K, W, H, tile=8, capacity=2)
    bare = render_boxes(rooms, idx, T, K, W, H, tile=8, capacity=2, rgb=False)
    np.testing.assert_array_equal(bare.depth, full.depth)
    np.testing.assert_array_equal(bare.instance, full.instance)
    assert bare.rgb.shape == (len(POSES), 2, 0, 0, 3)


def test_obs_shapes_dtypes_and_cameras(reference):
    T, obs = reference
    B, V = T.shape[:2]
    assert obs.rgb.shape == (B, V, H, W, 3) and obs.rgb.dtype == jnp.uint8
    assert obs.depth.shape == (B, V, H, W) and obs.depth.dtype == jnp.float32
    assert obs.instance.shape == (B, V, H, W) and obs.instance.dtype == jnp.int32
    np.testing.assert_array_equal(obs.K, np.broadcast_to(K, (B, V, 3, 3)))
    np.testing.assert_array_equal(obs.T_c2w, T)


def test_backprojected_depth_lies_on_the_surface_of_the_hit_instance(reference):
    T, obs = reference
    boxes = two_rooms()
    v, u = jnp.meshgrid(jnp.arange(H, dtype=jnp.float32), jnp.arange(W, dtype=jnp.float32),
                        indexing="ij")
    for i in range(T.shape[0]):
        p = np.asarray(camera.backproject(u, v, obs.depth[i, 0], K, T[i, 0]))  # [H, W, 3]
        inst = np.asarray(obs.instance[i, 0])
        hit = inst >= 0
        # Signed distance of each point to each box (0 on its surface, < 0 inside).
        sd = np.max(np.maximum(boxes.lo - p[..., None, :], p[..., None, :] - boxes.hi), -1)
        own = boxes.instance[None, None, :] == inst[..., None]
        dist = np.min(np.where(own, np.abs(sd), np.inf), -1)
        assert np.all(dist[hit] < 1e-3 * np.maximum(1.0, np.asarray(obs.depth[i, 0])[hit]))
        # ... and inside no other box (nothing occludes it).
        assert np.all(np.where(~own, sd, np.inf).min(-1)[hit] > -1e-3)


def test_rays_that_hit_nothing_give_zero_depth_and_no_instance(rooms):
    # Far outside the house, looking away from it, tilted up.
    T = camera.camera_pose(jnp.array([[[30.0, 30.0]]]), jnp.array([[math.radians(45)]]),
                           1.5, 40.0)
    obs = render_boxes(rooms, jnp.zeros(1, jnp.int32), T, K, W, H)
    assert np.all(np.asarray(obs.depth) == 0.0)
    assert np.all(np.asarray(obs.instance) == -1)
    assert np.all(np.asarray(obs.rgb) == 0)


def test_several_scenes_per_batch_and_vmap_consistency():
    boxes = two_rooms()
    offset = np.array([10.0, -3.0, 0.0], np.float32)
    scene = pack_scenes([boxes, shifted(boxes, offset)])
    T = poses_c2w(POSES[:2], views=1)  # [2, 1, 4, 4]
    T_shift = T.at[..., :3, 3].add(jnp.asarray(offset))
    # Slot 0 sees scene 0, slot 1 the shifted scene from the shifted pose: same pictures.
    both = render_boxes(scene, jnp.array([0, 1]), jnp.stack([T[0], T_shift[1]]), K, W, H)
    alone = render_boxes(scene, jnp.array([0, 0]), T, K, W, H)
    np.testing.assert_allclose(both.depth, alone.depth, atol=1e-4)
    assert np.mean(np.asarray(both.instance) == np.asarray(alone.instance)) > 0.999
    # vmap over an extra leading axis equals rendering each element on its own.
    idx = jnp.array([[0, 1], [1, 0]], jnp.int32)
    Ts = jnp.stack([jnp.stack([T[0], T_shift[1]]), jnp.stack([T_shift[0], T[1]])])
    batched = jax.vmap(lambda i, t: render_boxes(scene, i, t, K, W, H))(idx, Ts)
    for j in range(2):
        one = render_boxes(scene, idx[j], Ts[j], K, W, H)
        np.testing.assert_array_equal(batched.depth[j], one.depth)
        np.testing.assert_array_equal(batched.instance[j], one.instance)
        np.testing.assert_array_equal(batched.rgb[j], one.rgb)
