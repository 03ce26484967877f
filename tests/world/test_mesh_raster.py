import numpy as np
import pytest

from acejax.world.grid import GridSpec
from acejax.world.mesh_raster import (cells_under, clip_to_slab, near_mask, polygon_distance,
                                      unit_normals)


def _shoelace(p):
    x, y = p[:, 0], p[:, 1]
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def test_clip_vertical_triangle_to_a_band():
    # a vertical right triangle in the plane y = 0: corners (0,0,0), (2,0,0), (0,0,2)
    tri = np.array([[[0.0, 0, 0], [2, 0, 0], [0, 0, 2]]])
    poly, count = clip_to_slab(tri, 0.5, 1.0)
    assert count.tolist() == [4]
    q = poly[0, :4]
    assert np.all((q[:, 2] >= 0.5 - 1e-12) & (q[:, 2] <= 1.0 + 1e-12))
    # the band's piece of the triangle is the trapezoid x in [0, 2 - z], z in [0.5, 1]
    xz = q[:, [0, 2]]
    assert _shoelace(xz) == pytest.approx(0.5 * (1.5 + 1.0) * 0.5)


def test_clip_keeps_inside_and_drops_outside():
    inside = [[0.0, 0, 0.6], [1, 0, 0.7], [0, 1, 0.8]]
    above = [[0.0, 0, 2.0], [1, 0, 2.5], [0, 1, 3.0]]
    cut_twice = [[0.0, 0, 0.0], [1, 0, 0.0], [0, 1, 3.0]]  # crosses both planes: a quad
    poly, count = clip_to_slab(np.array([inside, above, cut_twice]), 0.5, 1.0)
    assert count[0] == 3 and count[1] == 0 and count[2] == 4
    np.testing.assert_allclose(poly[0, :3], inside)
    # padding repeats vertex 0
    np.testing.assert_allclose(poly[0, 3:], np.repeat(poly[0, :1], 2, 0))
    # a triangle with one corner under and one above the band gives a pentagon
    tri = np.array([[[0.0, 0, 0.0], [1, 0, 0.75], [0, 1, 1.5]]])
    _, c = clip_to_slab(tri, 0.5, 1.0)
    assert c[0] == 5


def _brute_distance(p, poly):
    """Distance from p to a filled convex polygon by dense sampling (reference)."""
    a = poly[:, :2]
    n = len(a)
    u = np.linspace(0, 1, 201)
    pts = [a[k] + u[:, None] * (a[(k + 1) % n] - a[k]) for k in range(n)]
    edge = np.concatenate(pts)
    d = np.min(np.linalg.norm(edge - p, axis=1))
    e = np.roll(a, -1, 0) - a
    cr = e[:, 0] * (p[1] - a[:, 1]) - e[:, 1] * (p[0] - a[:, 0])
    inside = all(c >= 0 for c in cr) or all(c <= 0 for c in cr)
    return 0.0 if inside else d


def test_polygon_distance_matches_a_sampled_reference():
    rng = np.random.default_rng(0)
    for _ in range(40):
        tri = rng.uniform(-1, 1, (3, 3))
        p = rng.uniform(-2, 2, 2)
        poly = np.concatenate([tri, np.repeat(tri[:1], 2, 0)])[None]
        d = polygon_distance(np.array([p[0]]), np.array([p[1]]), poly, np.array([3]))[0]
        assert d == pytest.approx(_brute_distance(p, tri), abs=2e-2)


def test_edge_on_polygon_is_its_segment():
    # a vertical wall seen from above projects to the segment (0,0)-(1,0): a point on the
    # segment's line but beyond its end is not "inside"
    wall = np.array([[[0.0, 0, 0.2], [1, 0, 0.2], [1, 0, 1.0], [0, 0, 1.0], [0, 0, 0.2]]])
    d = polygon_distance(np.array([2.0, 0.5]), np.array([0.0, 0.3]), np.repeat(wall, 2, 0),
                         np.array([4, 4]))
    np.testing.assert_allclose(d, [1.0, 0.3])


def test_near_mask_of_a_square_matches_the_disc_rule():
    spec = GridSpec((-1.0, -1.0), 0.1, (20, 20))
    sq = np.array([[[-0.25, -0.25, 0.5], [0.25, -0.25, 0.5], [0.25, 0.25, 0.5], [-0.25, 0.25, 0.5],
                    [-0.25, -0.25, 0.5]]])
    got = near_mask(spec, sq, np.array([4]), 0.18)
    xs = -1.0 + (np.arange(20) + 0.5) * 0.1
    dx = np.maximum(np.abs(xs) - 0.25, 0)
    want = (dx[:, None] ** 2 + dx[None, :] ** 2) < 0.18 ** 2
    np.testing.assert_array_equal(got, want)


def test_cells_under_a_tilted_triangle_and_its_height():
    spec = GridSpec((0.0, 0.0), 0.1, (10, 10))
    tri = np.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 1.0], [0.0, 1.0, 0.0]]])  # z = x
    rows, i, j, z = (np.concatenate(a) for a in zip(*cells_under(spec, tri)))
    cx = (i + 0.5) * 0.1
    cy = (j + 0.5) * 0.1
    assert np.all(cx + cy <= 1.0 + 1e-9)
    assert len(i) == sum(1 for a in range(10) for b in range(10) if (a + b + 1) * 0.1 <= 1.0 + 1e-9)
    np.testing.assert_allclose(z, cx)
    n, area = unit_normals(tri)
    assert area[0] == pytest.approx(0.5 * np.sqrt(2))
    np.testing.assert_allclose(np.abs(n[0]), [np.sqrt(0.5), 0, np.sqrt(0.5)])
