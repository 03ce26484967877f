import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from acejax.render import camera
from acejax.render.box import render_boxes
from acejax.render.types import SceneError, pack_scenes

from .scenes import POSES, shifted, two_rooms

mesh_mod = pytest.importorskip("acejax.render.mesh", reason="warp-lang is not installed")
TriangleMesh = mesh_mod.TriangleMesh

W, H = 48, 36
K = camera.intrinsics(W, H, 120.0)


def poses_c2w(poses, views):
    yaws = camera.panorama_yaws(jnp.asarray(poses[:, 2]), views)
    xy = jnp.broadcast_to(jnp.asarray(poses[:, None, :2]), yaws.shape + (2,))
    return camera.camera_pose(xy, yaws, 1.5, -30.0)


@pytest.fixture(scope="module")
def scenes():
    boxes = two_rooms()
    offset = np.array([0.0, 20.0, 0.0], np.float32)
    pair = [boxes, shifted(boxes, offset)]
    meshes = mesh_mod.pack_meshes([mesh_mod.boxes_to_mesh(b) for b in pair])
    yield pack_scenes(pair), meshes, offset
    mesh_mod.release_meshes(meshes)


def test_box_triangulation_is_closed_and_wound_outwards():
    boxes = two_rooms()
    mesh = mesh_mod.boxes_to_mesh(boxes)
    assert mesh.faces.shape == (12 * len(boxes), 3)
    tri = mesh.vertices[mesh.faces]  # [F, 3, 3]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    centre = np.repeat((boxes.lo + boxes.hi) / 2, 12, axis=0)
    assert np.all(np.einsum("fi,fi->f", normal, tri.mean(1) - centre) > 0)
    # Every edge of a box's surface is shared by exactly two of its triangles.
    edges = np.sort(np.stack([mesh.faces[:, [0, 1]], mesh.faces[:, [1, 2]],
                              mesh.faces[:, [2, 0]]], 1).reshape(-1, 2), 1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert np.all(counts == 2)
    np.testing.assert_array_equal(mesh.face_instance, np.repeat(boxes.instance, 12))


def test_mesh_and_box_renderers_agree_on_the_same_house(scenes):
    boxes, meshes, _ = scenes
    T = poses_c2w(POSES, views=4)
    idx = jnp.zeros(len(POSES), jnp.int32)
    a = render_boxes(boxes, idx, T, K, W, H)
    b = mesh_mod.render_mesh(meshes, idx, T, K, W, H)
    hit = np.asarray(a.depth) > 0
    assert hit.mean() > 0.99
    close = np.abs(np.asarray(a.depth) - np.asarray(b.depth)) < 0.01
    assert close[hit].mean() >= 0.99
    assert (np.asarray(a.instance) == np.asarray(b.instance))[hit].mean() >= 0.99
    assert np.mean(np.all(np.asarray(a.rgb) == np.asarray(b.rgb), -1)) >= 0.99
    np.testing.assert_array_equal(b.T_c2w, T)


def test_several_meshes_per_batch_under_jit_and_vmap(scenes):
    _, meshes, offset = scenes
    T = poses_c2w(POSES[:2], views=1)
    T_shift = T.at[..., :3, 3].add(jnp.asarray(offset))
    render = jax.jit(lambda i, t: mesh_mod.render_mesh(meshes, i, t, K, W, H))
    mixed = render(jnp.array([0, 1]), jnp.stack([T[0], T_shift[1]]))
    plain = render(jnp.array([0, 0]), T)
    np.testing.assert_allclose(mixed.depth, plain.depth, atol=1e-4)
    assert np.mean(np.asarray(mixed.instance) == np.asarray(plain.instance)) > 0.999
    idx = jnp.array([[0, 1], [1, 0]], jnp.int32)
    Ts = jnp.stack([jnp.stack([T[0], T_shift[1]]), jnp.stack([T_shift[0], T[1]])])
    batched = jax.vmap(render)(idx, Ts)
    for j in range(2):
        one = render(idx[j], Ts[j])
        np.testing.assert_array_equal(batched.depth[j], one.depth)
        np.testing.assert_array_equal(batched.instance[j], one.instance)


def test_mesh_rays_that_hit_nothing(scenes):
    _, meshes, _ = scenes
    T = camera.camera_pose(jnp.array([[[30.0, -30.0]]]), jnp.array([[math.radians(-45)]]),
                           1.5, 40.0)
    obs = mesh_mod.render_mesh(meshes, jnp.zeros(1, jnp.int32), T, K, W, H)
    assert np.all(np.asarray(obs.depth) == 0) and np.all(np.asarray(obs.instance) == -1)
    assert np.all(np.asarray(obs.rgb) == 0)


def test_pack_meshes_rejects_malformed_meshes():
    v = np.zeros((3, 3), np.float32)
    f = np.array([[0, 1, 2]], np.int32)
    ok = dict(vertices=v, faces=f, face_instance=np.zeros(1, np.int32),
              face_rgb=np.zeros((1, 3), np.uint8))
    with pytest.raises(SceneError, match=r"meshes\[0\]\.faces.*out of range"):
        mesh_mod.pack_meshes([TriangleMesh(**{**ok, "faces": f + 1})])
    with pytest.raises(SceneError, match=r"meshes\[0\]\.face_rgb"):
        mesh_mod.pack_meshes([TriangleMesh(**{**ok, "face_rgb": np.zeros((2, 3), np.uint8)})])
    with pytest.raises(SceneError, match=r"meshes\[0\]\.vertices"):
        mesh_mod.pack_meshes([TriangleMesh(**{**ok, "vertices": v[:, :2]})])


def test_exported_glb_renders_like_the_house_boxes(tmp_path):
    # The agreement check: a procedural house through the box renderer, and the same
    # house exported to GLB, loaded back and drawn by the Warp mesh renderer.
    from acejax.render.bench import sample_poses
    from acejax.world.house import generate_house
    from acejax.world.mesh import export_glb, load_scene_mesh

    house = generate_house(3)
    path = tmp_path / "house.glb"
    export_glb(house, path)
    loaded = load_scene_mesh(path)
    meshes = mesh_mod.pack_meshes([loaded])
    try:
        poses = np.concatenate([[[*house.start_xy, house.start_yaw]], sample_poses(house, 3, 1)])
        T = poses_c2w(poses.astype(np.float32), views=4)
        idx = jnp.zeros(len(poses), jnp.int32)
        a = render_boxes(pack_scenes([house.boxes]), idx, T, K, W, H)
        b = mesh_mod.render_mesh(meshes, idx, T, K, W, H)
    finally:
        mesh_mod.release_meshes(meshes)
    hit = np.asarray(a.depth) > 0
    assert hit.mean() > 0.95
    close = np.abs(np.asarray(a.depth) - np.asarray(b.depth)) < 0.01
    assert close[hit].mean() >= 0.99
    assert (np.asarray(a.instance) == np.asarray(b.instance))[hit].mean() >= 0.99
    assert len(np.unique(np.asarray(a.instance))) > 10


def test_release_waits_for_renders_still_running():
    # JAX dispatches asynchronously: freeing the BVH under a running kernel would crash.
    mesh = mesh_mod.boxes_to_mesh(two_rooms())
    T = poses_c2w(POSES, views=4)
    idx = jnp.zeros(len(POSES), jnp.int32)
    scene = mesh_mod.pack_meshes([mesh])
    obs = mesh_mod.render_mesh(scene, idx, T, K, W, H)
    mesh_mod.release_meshes(scene)
    again = mesh_mod.pack_meshes([mesh])
    try:
        np.testing.assert_array_equal(obs.depth, mesh_mod.render_mesh(again, idx, T, K, W, H).depth)
    finally:
        mesh_mod.release_meshes(again)
