"""Frontiers (Eq. 2): cells, components, angular splits, minimum size, capacity; the per-frontier
centroid, direction, reveal mask, κ (Eq. 22) and target; against the NumPy reference."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from acejax.config import MapConfig
from acejax.mapping import reference as ref
from acejax.mapping.frontiers import KAPPA_EPS, kappa
from acejax.mapping.state import init_map

from .conftest import ROOM_BOUNDS, SMALL
from .helpers import derive_island_j, frontier_sets, frontiers_j, step_both

N = 80


def _map(explored, island=None, coverage=None, config=SMALL):
    m = init_map(ROOM_BOUNDS, config)  # origin (-1, -1.5)
    explored = np.asarray(explored, bool)
    return dataclasses.replace(
        m, explored=explored, island=explored if island is None else np.asarray(island, bool),
        coverage=np.zeros((N, N), bool) if coverage is None else np.asarray(coverage, bool))


def _pose_of_cell(m, i, j):
    o = np.asarray(m.origin)
    return np.array([o[0] + (i + 0.5) * 0.1, o[1] + (j + 0.5) * 0.1, 0.0], np.float32)


def _check_against_reference(m, pose):
    fr = frontiers_j(m, pose)
    r = ref.RefMap.from_state(m)
    expected, overflow, cell_overflow = ref.frontiers(r, pose)
    assert int(fr.count) == len(expected)
    assert int(fr.overflow) == overflow and int(fr.cell_overflow) == cell_overflow
    got = frontier_sets(fr)
    for k, e in enumerate(expected):
        assert got[k] == set(e.cells), k
        assert int(fr.size[k]) == len(e.cells)
        np.testing.assert_allclose(np.asarray(fr.centroid[k]), e.centroid, atol=1e-5)
        np.testing.assert_allclose(np.asarray(fr.direction[k]), e.direction, atol=1e-5)
        np.testing.assert_array_equal(np.asarray(fr.reveal_origin[k]), e.reveal_origin)
        np.testing.assert_array_equal(np.asarray(fr.reveal_mask[k]), e.reveal_mask)
        assert abs(float(fr.kappa[k]) - e.kappa) <= 1e-5
        np.testing.assert_array_equal(np.asarray(fr.target_cell[k]), e.target_cell)
    assert not np.asarray(fr.valid[len(expected):]).any()
    return fr


def test_straight_frontier_by_hand():
    explored = np.zeros((N, N), bool)
    explored[:40] = True  # x < 3.0 m explored
    cov = np.zeros((N, N), bool)
    cov[40:50, :] = True  # 1 m of unexplored space seen beyond the frontier
    m = _map(explored, coverage=cov)
    pose = _pose_of_cell(m, 20, 40)
    fr = _check_against_reference(m, pose)
    assert int(fr.count) == 1
    np.testing.assert_array_equal(np.argwhere(np.asarray(fr.cell_label) == 0)[:, 0], 39)
    assert int(fr.size[0]) == N
    # f: mean cell centre; d: towards the unexplored side (+x)
    np.testing.assert_allclose(np.asarray(fr.centroid[0]), [-1.0 + 3.95, -1.5 + 4.0], atol=1e-5)
    np.testing.assert_allclose(np.asarray(fr.direction[0]), [1.0, 0.0], atol=1e-6)
    # m(F): unexplored cells within 35 cells of f's cell (39, 40) with offset·d > 0
    ii, jj = np.meshgrid(np.arange(N), np.arange(N), indexing="ij")
    oi, oj = ii - 39, jj - 40
    mask = (~explored) & (oi ** 2 + oj ** 2 <= 35 ** 2) & (oi > 0)
    o = np.asarray(fr.reveal_origin[0])
    R = fr.reveal_mask.shape[-1]
    dense = np.zeros((N, N), bool)
    dense[o[0]:o[0] + R, o[1]:o[1] + R] = np.asarray(fr.reveal_mask[0])
    np.testing.assert_array_equal(dense, mask)
    want = np.sum(mask & cov) / (np.sum(mask) + KAPPA_EPS)  # Eq. 22
    assert float(fr.kappa[0]) == pytest.approx(want, abs=1e-6)
    assert 0.2 < want < 0.4
    np.testing.assert_allclose(np.asarray(kappa(fr.reveal_mask, fr.reveal_origin, cov))[0], want,
                               atol=1e-6)
    # target: the island cell nearest f's cell, which is itself on the island
    np.testing.assert_array_equal(np.asarray(fr.target_cell[0]), [39, 40])
    np.testing.assert_allclose(np.asarray(fr.target_xy[0]), [-1.0 + 3.95, -1.5 + 4.05], atol=1e-5)


def _disk(ci, cj, radius):
    ii, jj = np.meshgrid(np.arange(N), np.arange(N), indexing="ij")
    return (ii - ci) ** 2 + (jj - cj) ** 2 <= radius ** 2


def test_a_ring_seen_from_inside_is_split_into_arcs_of_at_most_150_degrees():
    m = _map(_disk(40, 40, 15))
    # off the ring's centre: exact symmetry would make the widest bearing gap a tie that
    # float32 rounding (XLA's atan2 against NumPy's) breaks either way
    pose = _pose_of_cell(m, 40, 40) + np.array([0.031, -0.017, 0.0], np.float32)
    fr = _check_against_reference(m, pose)
    assert int(fr.count) == 3  # ⌈~360° / 150°⌉
    sizes = np.asarray(fr.size[:3])
    assert sizes.max() - sizes.min() <= 4
    o = np.asarray(m.origin)[:2]
    for k in range(3):
        ij = np.argwhere(np.asarray(fr.cell_label) == k)
        xy = o + (ij + 0.5) * 0.1 - pose[:2]
        ang = np.sort(np.arctan2(xy[:, 1], xy[:, 0]))
        gaps = np.append(np.diff(ang), ang[0] + 2 * math.pi - ang[-1])
        assert 2 * math.pi - gaps.max() <= math.radians(150.0) + 1e-6
        # each arc's direction points away from the agent, into the unknown
        f = np.asarray(fr.centroid[k]) - pose[:2]
        assert np.dot(f, np.asarray(fr.direction[k])) > 0.9 * np.linalg.norm(f)


def test_the_same_ring_seen_from_outside_is_not_split():
    explored = _disk(40, 40, 15)
    m = _map(explored, island=explored)
    # bearings seen from a point 6 m away span well under 150°
    fr = _check_against_reference(m, _pose_of_cell(m, 40, 100) + [0.031, -0.017, 0.0])
    assert int(fr.count) == 1


def test_small_frontiers_are_dropped_and_overflow_is_counted():
    explored = np.zeros((N, N), bool)
    explored[10:70, 10:70] = True
    explored[10:70, 40] = False  # a slit: two long frontiers along it
    explored[30, 10:40] = False  # and a notch
    island = explored.copy()
    m = _map(explored, island)
    cfg = dataclasses.replace(m.spec, max_frontiers=2)
    m2 = dataclasses.replace(m, spec=cfg)
    pose = _pose_of_cell(m, 20, 20) + np.array([0.031, -0.017, 0.0], np.float32)
    fr_all = _check_against_reference(m, pose)
    fr = _check_against_reference(m2, pose)
    assert int(fr.count) == 2 and int(fr.overflow) == int(fr_all.count) - 2 > 0
    assert list(np.asarray(fr.size)) == list(np.asarray(fr_all.size[:2]))
    big = dataclasses.replace(m.spec, min_frontier_cells=10_000)
    fr_none = frontiers_j(dataclasses.replace(m, spec=big), pose)
    assert int(fr_none.count) == 0 and int(fr_none.overflow) == 0
    assert not np.any(np.asarray(fr_none.cell_label) >= 0)


def test_cell_capacity_overflow_is_counted():
    m = _map(_disk(40, 40, 15))
    small = dataclasses.replace(m.spec, max_frontier_cells=40)
    pose = _pose_of_cell(m, 40, 40) + np.array([0.031, -0.017, 0.0], np.float32)
    fr = _check_against_reference(dataclasses.replace(m, spec=small), pose)
    n_cells = int(np.sum(ref.frontier_cells(np.asarray(m.explored), np.asarray(m.island))[0]))
    assert int(fr.cell_overflow) == n_cells - 40
    assert int(np.sum(np.asarray(fr.cell_label) >= 0)) <= 40


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2 ** 31 - 1))
def test_random_maps_match_the_reference(seed):
    rng = np.random.default_rng(seed)
    explored = np.zeros((N, N), bool)
    for _ in range(int(rng.integers(2, 7))):  # a few overlapping rectangles and disks
        a, b = rng.integers(5, 75, 2)
        if rng.random() < 0.5:
            explored |= _disk(a, b, int(rng.integers(4, 18)))
        else:
            explored[a:a + rng.integers(3, 30), b:b + rng.integers(3, 30)] = True
    obstacle = explored & (rng.random((N, N)) < 0.03)
    cov = rng.random((N, N)) < rng.uniform(0.0, 1.0)
    m = dataclasses.replace(_map(explored, coverage=cov), obstacle=obstacle)
    start = np.argwhere(explored & ~obstacle)
    i, j = start[rng.integers(len(start))]
    m = derive_island_j(m, np.array([i, j], np.int32))
    _check_against_reference(m, _pose_of_cell(m, i, j) + [0.031, -0.017, 0.0])


def test_room_frontiers_lie_on_the_boundary_and_face_the_unknown(walk):
    m = init_map(ROOM_BOUNDS, SMALL)
    r = ref.RefMap.empty(m.spec, np.asarray(m.origin))
    for pose, obs in walk:
        m, r = step_both(m, r, pose, obs)
    fr = frontiers_j(m, walk[-1][0])
    n = int(fr.count)
    assert n >= 1
    explored, island = np.asarray(m.explored), np.asarray(m.island)
    obstacle = np.asarray(m.obstacle)
    pad = np.pad(~explored, 1)
    for k in range(n):
        cells = np.argwhere(np.asarray(fr.cell_label) == k)
        assert island[cells[:, 0], cells[:, 1]].all()  # free island cells, never in a wall
        assert not obstacle[cells[:, 0], cells[:, 1]].any()
        unk = np.zeros(2)
        for i, j in cells:  # every cell borders unexplored space (Eq. 2)
            nb = pad[i:i + 3, j:j + 3]
            assert nb.any()
            di, dj = np.nonzero(nb)
            unk += np.sum(np.stack([di - 1, dj - 1], -1), 0)
        assert np.dot(unk, np.asarray(fr.direction[k])) > 0
        t = np.asarray(fr.target_cell[k])
        assert island[t[0], t[1]]
    _check_against_reference(m, walk[-1][0])


def test_doorway_frontier_is_kept_at_the_default_minimum():
    """A room explored up to a wall with a 0.8 m doorway (8 island cells face the unexplored
    room beyond) has one frontier with the default MapConfig: a minimum of 10 cells once dropped
    every doorway of our houses and stranded the agent in its first room."""
    assert MapConfig().min_frontier_cells <= 8
    config = dataclasses.replace(SMALL, min_frontier_cells=MapConfig().min_frontier_cells)
    explored = np.zeros((N, N), bool)
    explored[:41] = True  # the room and its wall column i = 40
    island = np.zeros((N, N), bool)
    island[:40] = True
    island[40, 30:38] = True  # the doorway through the wall
    m = _map(explored, island, config=config)
    m = dataclasses.replace(m, obstacle=explored & ~island)
    fr = _check_against_reference(m, _pose_of_cell(m, 20, 34))
    assert int(fr.count) == 1
    assert frontier_sets(fr)[0] == {(40, j) for j in range(30, 38)}
    np.testing.assert_allclose(np.asarray(fr.direction[0]), [1.0, 0.0], atol=1e-6)
