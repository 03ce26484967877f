"""Visual coverage (Eq. 21): reach, occlusion, accumulation, per-slot range, reference."""

import math

import jax
import numpy as np
import pytest

from acejax.mapping import reference as ref
from acejax.mapping.state import init_map

from .conftest import CAM, ROOM_BOUNDS, SMALL
from .helpers import coverage_j, iou, step_both, views
from .scenes import panorama, room_boxes

BIG_ROOM = room_boxes(size=(7.6, 7.6))
BIG_BOUNDS = (np.array([-0.2, -0.2, 0.0]), np.array([7.8, 7.8, 2.6]))


def _cells_xy(m, mask):
    ij = np.argwhere(np.asarray(mask))
    return np.asarray(m.origin)[:2] + (ij + 0.5) * m.spec.voxel_m


def test_360_scan_covers_a_disk_of_the_coverage_range():
    m = init_map(BIG_BOUNDS, SMALL)
    m = coverage_j(m, views(panorama(BIG_ROOM, (3.83, 3.77), 0.2, CAM)))
    xy = _cells_xy(m, m.coverage)
    r = np.linalg.norm(xy - [3.83, 3.77], axis=-1)
    assert r.max() <= 3.5 + 0.075
    assert np.mean(r > 3.3) > 0.05  # coverage reaches out to the 3.5 m range ...
    assert len(xy) * 0.01 == pytest.approx(math.pi * 3.5 ** 2, rel=0.05)  # ... all around
    assert not np.asarray(m.explored).any()  # coverage alone explores nothing


def test_walls_block_coverage_beyond_the_hit_cell():
    m = init_map(ROOM_BOUNDS, SMALL)
    m = coverage_j(m, views(panorama(room_boxes(size=(6.0, 5.0)), (3.03, 0.87), 0.1, CAM)))
    xy = _cells_xy(m, m.coverage)
    # the wall y ∈ [-0.1, 0] is hit (its cells are covered), nothing behind it is
    assert np.any(xy[:, 1] < 0.0)
    assert xy[:, 1].min() >= -0.15 - 1e-6
    assert xy[:, 0].min() >= -0.15 - 1e-6 and xy[:, 0].max() <= 6.15 + 1e-6


def test_range_is_a_per_slot_setting():
    m = init_map(BIG_BOUNDS, SMALL)
    obs = views(panorama(BIG_ROOM, (3.83, 3.77), 0.2, CAM))
    short = coverage_j(m, obs, 2.0)
    r = np.linalg.norm(_cells_xy(m, short.coverage) - [3.83, 3.77], axis=-1)
    assert 1.9 < r.max() <= 2.0 + 0.075
    # larger than the map's range is clipped to it
    far = coverage_j(m, obs, 9.0)
    np.testing.assert_array_equal(np.asarray(far.coverage),
                                  np.asarray(coverage_j(m, obs).coverage))


def test_accumulates_over_steps_and_matches_reference(walk):
    m = init_map(ROOM_BOUNDS, SMALL)
    r = ref.RefMap.empty(m.spec, np.asarray(m.origin))
    prev = np.zeros(m.spec.shape[:2], bool)
    for pose, obs in walk:
        m, r = step_both(m, r, pose, obs)
        cov = np.asarray(m.coverage)
        assert np.all(cov >= prev) and cov.sum() > prev.sum()
        assert iou(cov, r.coverage) >= 0.99
        prev = cov
    # coverage sees farther than the 1.7 m integration range: seen ⊋ explored
    assert np.sum(cov & ~np.asarray(m.explored)) > 200


def test_views_from_different_places_each_use_their_own_window():
    m = init_map(ROOM_BOUNDS, SMALL)
    room = room_boxes(size=(6.0, 5.0))
    a = panorama(room, (1.03, 1.07), 0.0, CAM, views=1)
    b = panorama(room, (4.93, 3.97), math.pi, CAM, views=1)
    both = tuple(np.concatenate([x, y]) for x, y in zip(a, b))
    ab = coverage_j(m, views(both))
    expected = np.asarray(coverage_j(m, views(a)).coverage) | np.asarray(
        coverage_j(m, views(b)).coverage)
    np.testing.assert_array_equal(np.asarray(ab.coverage), expected)
    assert jax.tree.structure(ab) == jax.tree.structure(m)
