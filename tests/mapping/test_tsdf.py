"""TSDF fusion (projective, windowed), the voxel partition (Eq. 1) and the derived 2-D maps."""

import math

import numpy as np
import pytest

from acejax.config import MapConfig
from acejax.mapping import reference as ref
from acejax.mapping.state import init_map
from acejax.mapping.tsdf import FREE, OCCUPIED, UNKNOWN, voxel_classes

from .conftest import CAM, ROOM_BOUNDS, SMALL
from .helpers import integrate_j, iou, step_both, views
from .scenes import camera_pose, cast_depth, intrinsics, panorama, room_boxes


def test_voxel_partition_eq1():
    tsdf = np.array([127, 1, 0, -1, -127, 50], np.int8)
    weight = np.array([3, 1, 2, 1, 9, 0], np.uint8)
    np.testing.assert_array_equal(np.asarray(voxel_classes(tsdf, weight)),
                                  [FREE, FREE, OCCUPIED, OCCUPIED, OCCUPIED, UNKNOWN])


def _facing_wall(wall_x: float):
    """One view at (0, 0, 1.5) looking along +x (no tilt) at a wall x ∈ [wall_x, wall_x + 0.2]."""
    boxes = (np.array([[wall_x, -5.0, -1.0]]), np.array([[wall_x + 0.2, 5.0, 4.0]]))
    K = intrinsics(64, 64, 90.0)
    T = camera_pose((0.0, 0.0), 0.0, 1.5, 0.0)
    depth = cast_depth(boxes, K, T, 64, 64)
    return (depth[None], K[None].astype(np.float32), T[None].astype(np.float32))


def test_tsdf_values_across_a_wall():
    m = init_map((np.array([-1.0, -1.0, 0.0]), np.array([1.0, 1.0, 2.0])), SMALL)
    m = integrate_j(m, views(_facing_wall(1.0)))
    tsdf, weight = np.asarray(m.tsdf), np.asarray(m.weight)
    # voxel column on the optical axis: x centres (i + 0.5) 0.1 - 4, y = 0.05, z = 1.45 (k = 15)
    x = (np.arange(80) + 0.5) * 0.1 - 4.0
    col_t, col_w = tsdf[:, 40, 15], weight[:, 40, 15]
    i = {round(v, 2): n for n, v in enumerate(x)}
    # projective distance: depth 1.0 minus voxel z-depth x, over the 0.5 m truncation
    assert col_t[i[0.95]] == round(0.05 / 0.5 * 127) == 13
    assert col_t[i[1.05]] == -13
    assert col_t[i[1.45]] == round(-0.45 / 0.5 * 127)
    assert col_t[i[0.45]] == 127 and col_w[i[0.45]] == 1
    assert col_w[i[1.55]] == 0  # beyond the truncation behind the surface: unobserved
    assert col_w[i[-0.05]] == 0  # behind the camera
    # the obstacle band sees the wall; the space in front is explored and free
    assert bool(m.obstacle[i[1.05], 40]) and not bool(m.obstacle[i[0.95], 40])
    assert bool(m.explored[i[0.45], 40]) and bool(m.island[i[0.45], 40])


def test_integration_range_bounds_the_update():
    m = init_map((np.array([-1.0, -1.0, 0.0]), np.array([1.0, 1.0, 2.0])), SMALL)
    m = integrate_j(m, views(_facing_wall(3.0)))
    w = np.asarray(m.weight)
    assert w.any()
    i, j, k = np.nonzero(w)
    o = np.asarray(m.origin)
    p = o + (np.stack([i, j, k], -1) + 0.5) * 0.1
    dist = np.linalg.norm(p - [0.0, 0.0, 1.5], axis=-1)
    assert dist.max() <= 1.7 + 1e-5
    assert dist.max() > 1.6  # and it does reach the range
    assert not np.asarray(m.obstacle).any()  # the wall is 3 m away, out of range


def test_matches_reference_along_a_walk(walk):
    m = init_map(ROOM_BOUNDS, SMALL)
    r = ref.RefMap.empty(m.spec, np.asarray(m.origin))
    for pose, obs in walk:
        m, r = step_both(m, r, pose, obs)
        np.testing.assert_array_equal(np.asarray(m.weight), r.weight)
        assert np.abs(np.asarray(m.tsdf).astype(int) - r.tsdf).max() <= 1
        for name in ("explored", "obstacle", "island"):
            assert iou(getattr(m, name), getattr(r, name)) >= 0.99, name
        np.testing.assert_array_equal(np.asarray(m.agent_cell), r.agent_cell)
    assert np.asarray(m.obstacle).sum() > 50  # walls and the table were seen


def _cells_xy(m, mask):
    ij = np.argwhere(np.asarray(mask))
    return np.asarray(m.origin)[:2] + (ij + 0.5) * m.spec.voxel_m


def test_360_scan_from_room_centre_explores_a_disk_of_the_integration_range():
    boxes = room_boxes(size=(6.0, 5.0))
    m = init_map(ROOM_BOUNDS, SMALL)
    m = integrate_j(m, views(panorama(boxes, (3.0, 2.5), 0.1, CAM)))
    xy = _cells_xy(m, m.explored)
    r = np.linalg.norm(xy - [3.0, 2.5], axis=-1)
    assert r.max() <= 1.7 + 0.08  # cell centres within the range (+ half a cell diagonal)
    area = len(xy) * 0.01
    assert area == pytest.approx(math.pi * 1.7 ** 2, rel=0.06)
    # every cell well inside the disk is explored, free, and on the island
    yy, xx = np.meshgrid(np.arange(80), np.arange(80))
    c = np.asarray(m.origin)[:2]
    cx, cy = c[0] + (xx + 0.5) * 0.1, c[1] + (yy + 0.5) * 0.1
    inner = np.hypot(cx - 3.0, cy - 2.5) < 1.5
    assert np.asarray(m.explored)[inner].all() and np.asarray(m.island)[inner].all()
    assert not np.asarray(m.obstacle).any()


def test_walls_cut_the_explored_disk_and_bound_the_island():
    boxes = room_boxes(size=(6.0, 5.0))
    m = init_map(ROOM_BOUNDS, SMALL)
    m = integrate_j(m, views(panorama(boxes, (3.0, 0.8), 0.1, CAM)))
    explored = _cells_xy(m, m.explored)
    # nothing beyond the wall y ∈ [-0.1, 0] farther than the truncation behind it
    assert explored[:, 1].min() >= -0.1 - 0.5 - 0.05
    obstacle = _cells_xy(m, m.obstacle)
    assert len(obstacle) > 20 and np.all(obstacle[:, 1] < 0.05)  # only the wall
    island = _cells_xy(m, m.island)
    assert island[:, 1].min() > 0.0  # the island stays inside the room
    assert len(island) > 0.8 * np.sum(explored[:, 1] > 0.0)


def test_agent_cell_is_explored_and_seeds_the_island():
    # a camera looking at the sky sees nothing: only the agent's own cell is known
    m = init_map(ROOM_BOUNDS, SMALL)
    K = intrinsics(16, 16, 60.0).astype(np.float32)
    T = camera_pose((1.0, 1.0), 0.0, 1.5, 0.0).astype(np.float32)
    m = integrate_j(m, views((np.zeros((1, 16, 16), np.float32), K[None], T[None])))
    cell = tuple(np.asarray(m.agent_cell))
    assert np.asarray(m.explored).sum() == 1 and bool(m.explored[cell])
    assert np.asarray(m.island).sum() == 1 and bool(m.island[cell])
    assert not np.asarray(m.weight).any()


def test_weights_saturate_at_max_weight():
    cfg = MapConfig(extent_xy_m=8.0, max_weight=3)
    m = init_map((np.array([-1.0, -1.0, 0.0]), np.array([1.0, 1.0, 2.0])), cfg)
    obs = views(_facing_wall(1.0))
    for _ in range(5):
        m = integrate_j(m, obs)
    assert np.asarray(m.weight).max() == 3


def test_malformed_views_are_rejected_by_name():
    from acejax.mapping.coverage import coverage
    from acejax.mapping.tsdf import integrate

    m = init_map(ROOM_BOUNDS, SMALL)
    bad = views((np.zeros((2, 8, 8), np.float32), np.zeros((2, 3, 3), np.float32),
                 np.zeros((3, 4, 4), np.float32)))
    with pytest.raises(ValueError, match="integrate: obs.depth"):
        integrate(m, bad)
    with pytest.raises(ValueError, match="coverage: obs.depth"):
        coverage(m, bad)
