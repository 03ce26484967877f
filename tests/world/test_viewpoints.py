"""Goal view points: within 1 m of the footprint, reachable, with line of sight (checked by an
independent point-sampling reference), and blocked by walls."""

import numpy as np

from acejax.world.navgrid import navgrid
from acejax.world.viewpoints import _targets, object_view_points, segments_blocked, view_points

from .test_navgrid import one_room_house


def sampled_blocked(p0, p1, lo, hi, step=0.002):
    """Reference: march along the segment and test points against the box interiors."""
    n = int(np.ceil(np.linalg.norm(p1 - p0) / step)) + 1
    t = np.linspace(0, 1, n)[1:-1, None]
    pts = p0 + t * (p1 - p0)
    inside = np.all((pts[:, None] > lo[None] + 1e-5) & (pts[:, None] < hi[None] - 1e-5), -1)
    return bool(inside.any())


def test_segments_blocked_hand_cases():
    lo = np.array([[0.0, 0.0, 0.0]])
    hi = np.array([[1.0, 1.0, 1.0]])
    p0 = np.array([[-1.0, 0.5, 0.5], [-1.0, 2.0, 0.5], [-1.0, 0.5, 0.5], [0.5, 0.5, 2.0], [-1, 1.0, 0.5]])
    p1 = np.array([[2.0, 0.5, 0.5], [2.0, 2.0, 0.5], [-0.1, 0.5, 0.5], [0.5, 0.5, 1.0], [2, 1.0, 0.5]])
    # through; beside; stops short; ends on the top face; grazes a face (not the interior)
    np.testing.assert_array_equal(segments_blocked(p0, p1, lo, hi), [True, False, False, False, False])


def test_view_points_against_reference(house):
    ng = navgrid(house)
    rng = np.random.default_rng(0)
    objs = [o for o in house.objects if o.category not in ("window",)]
    pick = [objs[k] for k in rng.choice(len(objs), 8, replace=False)]
    vp = view_points(house, ng, [o.id for o in pick])
    b = house.boxes
    cats = np.array([house.instances[k].category for k in b.instance])
    assert np.all(vp.count() > 0)
    for o in pick:
        cells = vp.cells_of(o.id)
        assert np.all(ng.reachable[cells[:, 0], cells[:, 1]])
        own = list(o.box_ids)
        lo, hi = b.lo[own].astype(float), b.hi[own].astype(float)
        xy = ng.spec.to_world(cells).astype(float)
        dx = np.maximum(np.maximum(lo[None, :, 0] - xy[:, None, 0], xy[:, None, 0] - hi[None, :, 0]), 0)
        dy = np.maximum(np.maximum(lo[None, :, 1] - xy[:, None, 1], xy[:, None, 1] - hi[None, :, 1]), 0)
        assert np.all(np.hypot(dx, dy).min(1) <= 1.0 + 1e-6)
        np.testing.assert_allclose(vp.xy_of(o.id), xy, atol=1e-5)
        others = (b.instance != o.id) & ~np.isin(cats, ("floor", "ceiling"))
        olo, ohi = b.lo[others].astype(float), b.hi[others].astype(float)
        targets = _targets(lo, hi)
        for c in cells[rng.choice(len(cells), min(3, len(cells)), replace=False)]:
            cam = np.array([*ng.spec.to_world(c), 1.5], float)
            assert any(not sampled_blocked(cam, t, olo, ohi) for t in targets)
        # cells within range that were rejected see none of the targets
        near = set(map(tuple, cells))
        ii, jj = np.nonzero(ng.reachable)
        cand = np.stack([ii, jj], 1)
        cxy = ng.spec.to_world(cand).astype(float)
        d = np.hypot(np.maximum(np.maximum(lo[None, :, 0] - cxy[:, None, 0], cxy[:, None, 0] - hi[None, :, 0]), 0),
                     np.maximum(np.maximum(lo[None, :, 1] - cxy[:, None, 1], cxy[:, None, 1] - hi[None, :, 1]), 0)).min(1)
        rejected = [tuple(c) for c in cand[d <= 1.0] if tuple(c) not in near]
        for c in rejected[:3]:
            cam = np.array([*ng.spec.to_world(np.array(c)), 1.5], float)
            assert all(sampled_blocked(cam, t, olo, ohi) for t in targets)


def test_wall_blocks_line_of_sight():
    # a partition wall at x = 2 with a passage at y > 2.2; a vase just behind the wall
    part = ((1.95, 0.0, 0.0), (2.05, 2.2, 2.6))
    vase = ((2.1, 1.0, 0.0), (2.3, 1.2, 0.6))
    h = one_room_house([(part, "wall"), (vase, "vase")])
    ng = navgrid(h)
    cells = object_view_points(h, len(h.instances) - 1, ng, radius_m=1.0)
    xy = ng.spec.to_world(cells)
    assert len(cells) > 0
    assert np.all(xy[:, 0] > 2.05)  # nothing seen through the wall from the x < 2 side
    # without the wall the near side sees it
    h2 = one_room_house([(vase, "vase")])
    xy2 = ng.spec.to_world(object_view_points(h2, len(h2.instances) - 1, navgrid(h2), radius_m=1.0))
    assert np.any(xy2[:, 0] < 1.95)
