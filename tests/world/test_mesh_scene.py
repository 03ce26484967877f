import dataclasses

import numpy as np
import pytest

from acejax.world.mesh import SceneMesh, house_mesh
from acejax.world.mesh_levels import floor_levels, start_levels
from acejax.world.mesh_scene import MeshLevel, MeshSceneError, MeshSceneSource, to_level_frame
from acejax.world.navgrid import navgrid

EXTENT = 25.6


def _two_storeys(house, dz=3.0):
    """The house's mesh and a copy ``dz`` higher (ids of the copy offset by 1000)."""
    m = house_mesh(house)
    up = m.vertices + np.array([0, 0, dz], np.float32)
    attrs = dict(m.instances)
    attrs.update({k + 1000: v for k, v in m.instances.items()})
    return SceneMesh(np.concatenate([m.vertices, up]),
                     np.concatenate([m.faces, m.faces + len(m.vertices)]),
                     np.concatenate([m.face_instance, m.face_instance + 1000]),
                     np.concatenate([m.face_rgb, m.face_rgb]), attrs, "two-storeys")


def test_levels_from_the_mesh_and_starts_on_them(house):
    mesh = _two_storeys(house)
    levels = floor_levels(mesh.vertices, mesh.faces)
    np.testing.assert_allclose([lv.z for lv in levels], [0.0, 3.0], atol=1e-6)
    s = house.start_xy
    starts = np.array([[s[0], s[1], 0.05], [s[0], s[1], 3.04], [s[0], s[1], 0.0],
                       [50.0, 50.0, 0.0]])
    on, why = start_levels(mesh.vertices, mesh.faces, levels, starts)
    assert on.tolist() == [0, 1, 0, -1]
    assert why[:3] == ["", "", ""] and why[3] == "no floor under the start"


def test_upper_level_is_the_house_in_its_own_frame(house):
    mesh = _two_storeys(house)
    s = house.start_xy
    up = MeshLevel(MeshSceneSource(mesh, np.array([[s[0], s[1], 3.03]]), level_z=3.0),
                   extent_m=EXTENT, name="two-storeys:L1")
    assert up.floor_z == 3.0
    assert up.mesh.vertices[:, 2].min() == pytest.approx(-3.05, abs=1e-5)
    box = navgrid(house, spec=up.nav.spec)
    inter = (box.reachable & up.nav.reachable).sum()
    assert inter / (box.reachable | up.nav.reachable).sum() >= 0.99
    assert up.start_cells[0] is not None and up.nav.reachable[up.start_cells[0]]
    assert up.nav.spec.shape == (256, 256)
    # the map grid centred on the record's bounds is the navigable grid's
    lo, hi = up.house.bounds
    centre = (lo[:2] + hi[:2]) / 2
    np.testing.assert_allclose(np.asarray(up.nav.spec.origin) + 12.8, centre, atol=1e-6)
    assert np.all(hi[:2] - lo[:2] <= EXTENT)
    # goal view points of an upper-storey object, from the upper level only
    obj = next(o for o in house.objects if o.category == "bed") if any(
        o.category == "bed" for o in house.objects) else house.objects[0]
    cells = up.view_point_cells(obj.id + 1000)
    assert len(cells) and up.nav.reachable[cells[:, 0], cells[:, 1]].all()
    assert len(up.view_point_cells(obj.id)) == 0  # the copy below is out of sight


def test_ground_truth_record(house):
    m = house_mesh(house)
    some, named = house.objects[0], house.objects[1]
    # the episode files' names fill in an instance the mesh leaves unnamed, never replace one
    m = dataclasses.replace(m, instances={i: ({k: v for k, v in a.items() if k != "category"}
                                              if i == some.id else a)
                                          for i, a in m.instances.items()})
    lvl = MeshLevel(MeshSceneSource(m, np.array([[*house.start_xy, 0.0]]),
                                    categories={some.id: "my goal name", named.id: "other"}),
                    extent_m=EXTENT)
    rec = lvl.house
    assert rec.rooms == [] and rec.seed == -1
    assert len(rec.instances) == len(house.instances)
    for inst, ref in zip(rec.instances, house.instances):
        assert inst.id == ref.id and inst.room_id == -1
        want = "my goal name" if ref.id == some.id else ref.category
        assert inst.category == want
        assert inst.color_name == ref.color_name and inst.state == ref.state
        ids = np.asarray(ref.box_ids)
        if len(ids):
            k = inst.box_ids[0]
            np.testing.assert_allclose(rec.boxes.lo[k], house.boxes.lo[ids].min(0), atol=1e-5)
            want = np.maximum(house.boxes.hi[ids].max(0), rec.boxes.lo[k] + 1e-3)
            np.testing.assert_allclose(rec.boxes.hi[k], want, atol=1e-5)
            assert rec.boxes.instance[k] == inst.id
    assert len(rec.extras["geometry_digest"]) == 16 and rec.extras["floor_z"] == 0.0
    vps = lvl.view_points()
    assert len(vps.object_ids) == sum(1 for o in rec.objects if o.box_ids)
    assert (vps.count() > 0).mean() > 0.8


def test_no_floor_under_the_starts_is_an_error(house):
    m = house_mesh(house)
    with pytest.raises(MeshSceneError, match="scan.glb: no episode start is on a floor level.*no floor under the start"):
        MeshLevel(MeshSceneSource(m, np.array([[80.0, 80.0, 0.0]])), extent_m=EXTENT,
                  name="scan.glb")
    with pytest.raises(MeshSceneError, match="scan.glb: the reachable area spans"):
        MeshLevel(MeshSceneSource(m, np.array([[*house.start_xy, 0.0]])), extent_m=5.0,
                  name="scan.glb")


def test_to_level_frame():
    p = np.array([[1.0, 2.0, 3.5], [0.0, 0.0, 3.0]])
    np.testing.assert_allclose(to_level_frame(p, 3.0), [[1.0, 2.0, 0.5], [0.0, 0.0, 0.0]])
    assert p[0, 2] == 3.5  # the input is not modified


def test_grid_topdown_of_a_level(house):
    from acejax.world.topdown import draw_path, render_grid_topdown
    lvl = MeshLevel(MeshSceneSource(house_mesh(house), np.array([[*house.start_xy, 0.0]])),
                    extent_m=EXTENT)
    img = render_grid_topdown(lvl.house, lvl.nav, px_per_m=10.0)
    lo, hi = lvl.house.bounds
    h, w = (int(np.ceil((hi[a] - lo[a]) * 10)) + 40 for a in (1, 0))
    assert img.shape == (h, w, 3)
    reach = np.all(img == (200, 226, 200), -1).mean()
    area = lvl.nav.reachable.sum() * 0.01 * 100 / (img.shape[0] * img.shape[1])
    assert reach == pytest.approx(area, rel=0.25)
    out = draw_path(img.copy(), lvl.house, [house.start_xy, house.start_xy + 1.0], px_per_m=10.0)
    assert (out != img).any()
