"""Navigable grid: disc-vs-box test against a brute-force reference, components, rooms."""

import numpy as np
import pytest

from acejax.world.grid import GridSpec
from acejax.world.navgrid import component_of, disc_blocked, navgrid
from acejax.world.types import BoxSet, House, Instance, Room


def brute_blocked(spec, lo, hi, r):
    out = np.zeros(spec.shape, bool)
    for i in range(spec.shape[0]):
        for j in range(spec.shape[1]):
            c = spec.to_world(np.array([i, j])).astype(np.float64)
            for a, b in zip(lo, hi):
                q = np.clip(c, a, b)
                if np.hypot(*(c - q)) < r:
                    out[i, j] = True
    return out


def test_disc_blocked_matches_brute_force():
    rng = np.random.default_rng(1)
    spec = GridSpec((-1.0, -0.5), 0.1, (30, 24))
    lo = rng.uniform(-1, 1.5, (5, 2))
    hi = lo + rng.uniform(0.02, 0.8, (5, 2))
    np.testing.assert_array_equal(disc_blocked(spec, lo, hi, 0.18), brute_blocked(spec, lo, hi, 0.18))


def one_room_house(extra_boxes=()):
    """A 4 m x 3 m room: floor, 4 walls, ceiling, and optional object boxes."""
    boxes = [((0, 0, -0.05), (4, 3, 0)),  # floor
             ((-0.1, -0.1, 0), (4.1, 0, 2.6)), ((-0.1, 3, 0), (4.1, 3.1, 2.6)),
             ((-0.1, 0, 0), (0, 3, 2.6)), ((4, 0, 0), (4.1, 3, 2.6)),
             ((0, 0, 2.6), (4, 3, 2.65))]
    cats = ["floor", "wall", "wall", "wall", "wall", "ceiling"]
    for b, c in extra_boxes:
        boxes.append(b)
        cats.append(c)
    insts = [Instance(k, c, 0, box_ids=(k,)) for k, c in enumerate(cats)]
    lo = np.array([b[0] for b in boxes], np.float32)
    hi = np.array([b[1] for b in boxes], np.float32)
    bs = BoxSet(lo, hi, np.arange(len(boxes), dtype=np.int32), np.full((len(boxes), 3), 128, np.uint8))
    return House(0, [Room(0, "bedroom", (0, 0), (4, 3))], insts, bs,
                 (np.array([-0.1, -0.1, -0.05]), np.array([4.1, 3.1, 2.65])), np.array([0.55, 0.55]), 0.0)


def test_navgrid_of_a_room_with_a_table_and_a_rug():
    table = ((1.5, 1.0, 0.0), (2.5, 2.0, 0.75))
    rug = ((0.2, 0.2, 0.0), (1.2, 1.2, 0.01))
    lamp = ((3.0, 0.5, 1.6), (3.4, 0.9, 2.0))  # above the agent's height: does not block
    h = one_room_house([(table, "dining table"), (rug, "rug"), (lamp, "lamp")])
    ng = navgrid(h)
    cx = ng.spec.origin[0] + (np.arange(ng.spec.shape[0]) + 0.5) * 0.1
    cy = ng.spec.origin[1] + (np.arange(ng.spec.shape[1]) + 0.5) * 0.1
    X, Y = np.meshgrid(cx, cy, indexing="ij")
    inside = (X > 0.18) & (X < 4 - 0.18) & (Y > 0.18) & (Y < 3 - 0.18)
    dx = np.maximum(np.maximum(1.5 - X, X - 2.5), 0)
    dy = np.maximum(np.maximum(1.0 - Y, Y - 2.0), 0)
    expect = inside & (np.hypot(dx, dy) >= 0.18)
    np.testing.assert_array_equal(ng.navigable, expect)
    np.testing.assert_array_equal(ng.floor, (X >= 0) & (X < 4) & (Y >= 0) & (Y < 3))
    assert ng.reachable.sum() == expect.sum()  # one component around the table
    assert set(np.unique(ng.room)) == {-1, 0}
    assert ng.reachable_area_m2 == pytest.approx(expect.sum() * 0.01)


def test_start_must_be_navigable():
    h = one_room_house()
    h.start_xy = np.array([0.05, 0.05])  # inside the wall's clearance
    with pytest.raises(ValueError, match="not navigable"):
        navgrid(h)


def test_component_of_is_eight_connected():
    m = np.zeros((5, 5), bool)
    m[0, 0] = m[1, 1] = m[2, 2] = True  # diagonal chain
    m[4, 0] = True
    comp = component_of(m, (0, 0))
    assert comp.sum() == 3 and not comp[4, 0]
    assert component_of(m, (3, 3)).sum() == 0


def test_house_navgrid_shapes(house):
    ng = navgrid(house)
    assert ng.navigable.shape == ng.spec.shape == ng.room.shape
    assert np.all(ng.navigable <= ng.floor) and np.all(ng.reachable <= ng.navigable)
    assert np.all(ng.room[ng.floor] >= 0)
    # the map grid of the agent (25.6 m square) holds the whole nav grid
    assert ng.spec.shape[0] * 0.1 <= 25.6 and ng.spec.shape[1] * 0.1 <= 25.6
