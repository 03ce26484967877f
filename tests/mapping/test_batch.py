"""Batching: a vmapped batch equals per-slot calls; the batched step compiles once per run."""

import jax
import jax.numpy as jnp
import numpy as np

from acejax.mapping.state import DepthViews, init_map
from acejax.mapping.step import map_step, map_step_batch
from acejax.mapping.views import frontier_view_poses

from .conftest import CAM, ROOM_BOUNDS, SMALL, WALK
from .scenes import panorama, room_boxes

step_j = jax.jit(map_step)


def _batch(room, poses):
    obs = [panorama(room, p[:2], p[2], CAM) for p in poses]
    return DepthViews(*(np.stack([o[k] for o in obs]) for k in range(3)))


def _slot(tree, b):
    return jax.tree.map(lambda a: a[b], tree)


def test_batch_equals_single_slot_calls(room):
    B = len(WALK)
    lo = np.stack([ROOM_BOUNDS[0]] * B)
    hi = np.stack([ROOM_BOUNDS[1]] * B)
    poses = np.array(WALK, np.float32)
    obs = _batch(room, poses)
    ranges = jnp.array([3.5, 2.5, 3.0], jnp.float32)
    batched = init_map((lo, hi), SMALL)
    singles = [init_map(ROOM_BOUNDS, SMALL) for _ in range(B)]
    for t in range(2):  # two steps, the slots at different places
        order = np.roll(np.arange(B), t)
        obs_t = jax.tree.map(lambda a: a[order], obs)
        batched, fr = map_step_batch(batched, obs_t, jnp.asarray(poses[order]), ranges)
        for b in range(B):
            singles[b], fr_b = step_j(singles[b], _slot(obs_t, b), poses[order][b], ranges[b])
            got = _slot(batched, b)
            for name in ("weight", "explored", "obstacle", "coverage", "island", "agent_cell"):
                np.testing.assert_array_equal(np.asarray(getattr(got, name)),
                                              np.asarray(getattr(singles[b], name)), name)
            assert np.abs(np.asarray(got.tsdf, int) - np.asarray(singles[b].tsdf, int)).max() <= 1
            fr_slot = _slot(fr, b)
            for name in ("cell_label", "target_cell", "valid", "reveal_mask"):
                np.testing.assert_array_equal(np.asarray(getattr(fr_slot, name)),
                                              np.asarray(getattr(fr_b, name)), name)
            np.testing.assert_allclose(np.asarray(fr_slot.kappa), np.asarray(fr_b.kappa),
                                       atol=1e-6)
    assert int(fr.count.sum()) > 0


def test_jit_traces_once_for_a_run(room):
    traces = []

    def counted(m, obs, pose, r):
        traces.append(1)
        return jax.vmap(map_step)(m, obs, pose, r)

    run = jax.jit(counted, donate_argnums=(0,))
    B = 2
    m = init_map((np.stack([ROOM_BOUNDS[0]] * B), np.stack([ROOM_BOUNDS[1]] * B)), SMALL)
    r = jnp.full((B,), 3.5, jnp.float32)
    for p in WALK:  # new data every step, same shapes: no retrace
        poses = np.array([p, WALK[0]], np.float32)
        obs = _batch(room, poses)
        m, fr = run(m, obs, jnp.asarray(poses), r)
    jax.block_until_ready(fr)
    assert len(traces) == 1


def test_frontier_view_poses_face_each_frontier(room):
    m = init_map(ROOM_BOUNDS, SMALL)
    pose = np.array(WALK[1], np.float32)
    m, fr = step_j(m, DepthViews(*panorama(room, pose[:2], pose[2], CAM)), pose, 3.5)
    T, yaw = frontier_view_poses(fr, pose, CAM)
    assert T.shape == (SMALL.max_frontiers, 4, 4)
    n = int(fr.count)
    assert n >= 1
    for k in range(n):
        fwd = np.asarray(T[k, :3, 2])  # camera z axis in the world
        to_f = np.asarray(fr.centroid[k]) - pose[:2]
        assert np.dot(fwd[:2], to_f) / (np.linalg.norm(fwd[:2]) * np.linalg.norm(to_f)) > 0.9999
        np.testing.assert_allclose(np.asarray(T[k, :3, 3]), [pose[0], pose[1], CAM.height_m],
                                   atol=1e-6)
        assert fwd[2] < 0  # tilted down as the agent's camera
    np.testing.assert_allclose(np.asarray(yaw[n:]), pose[2])  # invalid: the agent's yaw
