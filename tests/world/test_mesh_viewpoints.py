import numpy as np

from acejax.world.mesh import boxes_to_triangles, house_mesh
from acejax.world.mesh_viewpoints import SightMesh, mesh_object_view_points
from acejax.world.navgrid import NavGrid, navgrid
from acejax.world.grid import GridSpec
from acejax.world.viewpoints import object_view_points


def test_view_points_agree_with_the_box_rule(house):
    nav = navgrid(house)
    m = house_mesh(house)
    cats = np.array([i.category for i in house.instances])
    sight = SightMesh(m.vertices, m.faces, m.face_instance,
                      np.isin(cats[m.face_instance], ("floor", "ceiling")))
    inter = union = found = boxed = 0
    for o in house.objects[::3]:
        a = {tuple(c) for c in object_view_points(house, o.id, nav)}
        b = {tuple(c) for c in mesh_object_view_points(sight, o.id, nav)}
        assert all(nav.reachable[i, j] for i, j in b)
        inter, union = inter + len(a & b), union + len(a | b)
        found, boxed = found + bool(b), boxed + bool(a)
    # measured on seeds 0-2 over all objects: pooled IoU 0.975-0.976
    assert inter / union >= 0.9
    assert found >= 0.9 * boxed


def test_a_wall_hides_an_object():
    """A 1 m cube behind a wall: cells on its side see it, cells behind the wall do not."""
    lo = np.array([[1.0, 1.0, 0.0], [-3.0, -0.05, 0.0], [-3.0, -3.0, -0.05]])
    hi = np.array([[1.5, 1.5, 0.5], [3.0, 0.05, 2.5], [3.0, 3.0, 0.0]])
    v, f = boxes_to_triangles(lo, hi)
    inst = np.repeat(np.array([5, 1, 0], np.int32), 12)
    sight = SightMesh(v, f, inst, inst == 0)  # the floor is see-through
    spec = GridSpec((-3.0, -3.0), 0.1, (60, 60))
    free = np.ones(spec.shape, bool)
    nav = NavGrid(spec, free, free, free, np.full(spec.shape, -1, np.int32), (0, 0))
    cells = mesh_object_view_points(sight, 5, nav)
    xy = spec.to_world(cells)
    assert len(cells)
    assert np.all(xy[:, 1] > 0.0)  # none behind the wall (y <= -0.05)
    d = np.hypot(np.maximum(np.maximum(1.0 - xy[:, 0], xy[:, 0] - 1.5), 0),
                 np.maximum(np.maximum(1.0 - xy[:, 1], xy[:, 1] - 1.5), 0))
    assert d.max() <= 1.0 + 1e-6
    # a cell in front within 1 m sees it
    assert (spec.to_cell([0.55, 1.25]) == cells).all(1).any()
    # nothing is seen of an instance without faces
    assert mesh_object_view_points(sight, 9, nav).shape == (0, 2)
