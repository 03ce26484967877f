"""The mesh navigable grid against the box rule on triangulated procedural houses."""

import numpy as np
import pytest

from acejax.world.mesh import house_mesh
from acejax.world.mesh_navgrid import NavGridError, floor_heights, mesh_navgrid, snap_to
from acejax.world.navgrid import navgrid
from acejax.world.vocab import WALKABLE_CATEGORIES


def _walkable(house, mesh):
    cats = np.array([i.category for i in house.instances])
    return np.isin(cats[mesh.face_instance], WALKABLE_CATEGORIES)


def _iou(a, b):
    return (a & b).sum() / max((a | b).sum(), 1)


@pytest.mark.parametrize("seed", [0, 3, 7])
def test_mesh_grid_of_a_house_agrees_with_the_box_grid(houses, seed):
    house = houses[seed]
    box = navgrid(house)
    m = house_mesh(house)
    grid, cells = mesh_navgrid(m.vertices, m.faces, box.spec, [house.start_xy], _walkable(house, m))
    # reachable areas are the same (measured: IoU 1.0 on seeds 0-4); navigable differs only
    # inside tall furniture, where no start reaches
    assert _iou(box.reachable, grid.reachable) >= 0.99
    assert _iou(box.navigable, grid.navigable) >= 0.95
    assert _iou(box.floor, grid.floor) >= 0.95
    assert cells == [box.start_cell] and grid.start_cell == box.start_cell
    assert (grid.room == -1).all()


def test_without_labels_rugs_still_do_not_block(house):
    """An unlabelled scan: low flat surfaces (rugs) are walked over by the flat-and-low rule."""
    box = navgrid(house)
    m = house_mesh(house)
    grid, _ = mesh_navgrid(m.vertices, m.faces, box.spec, [house.start_xy], walkable=None)
    assert _iou(box.reachable, grid.reachable) >= 0.99


def test_floor_heights_and_errors(house):
    m = house_mesh(house)
    z = floor_heights(m.vertices, m.faces, [house.start_xy, [100.0, 100.0]], [0.3, 0.3])
    assert z[0] == pytest.approx(0.0, abs=1e-6) and np.isnan(z[1])
    spec = navgrid(house).spec
    with pytest.raises(NavGridError, match="no navigable cell"):
        mesh_navgrid(m.vertices, m.faces, spec, [[100.0, 100.0]], name="far.glb")
    # a mesh 2 m above the level has no floor at z = 0
    raised = m.vertices + np.array([0, 0, 2.0], np.float32)
    with pytest.raises(NavGridError, match="far.glb"):
        mesh_navgrid(raised, m.faces, spec, [], name="far.glb")


def test_snap_to_nearest_cell():
    from acejax.world.grid import GridSpec
    spec = GridSpec((0.0, 0.0), 0.1, (10, 10))
    mask = np.zeros((10, 10), bool)
    mask[5, 5] = True
    assert snap_to(mask, spec, [0.55, 0.55]) == (5, 5)
    assert snap_to(mask, spec, [0.3, 0.55]) == (5, 5)  # 0.25 m away
    assert snap_to(mask, spec, [0.0, 0.0], max_m=0.5) is None
