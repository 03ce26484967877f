"""Support relations of mesh scenes from geometry: resting within 3 cm on >= 50 % overlap."""

import dataclasses

import numpy as np

from acejax.world.mesh import SceneMesh, house_mesh
from acejax.world.mesh_scene import MeshLevel, MeshSceneSource
from acejax.world.mesh_support import support_ids
from acejax.tasks.navigation import describe_instance

from .conftest import box_house


def _supports(parts):
    m = house_mesh(box_house(parts))
    cats = {i: c for i, (c, _, _) in enumerate(parts)}
    return support_ids(m.vertices, m.faces, m.face_instance, cats)


TABLE = ("table", (0.0, 0.0, 0.0), (1.0, 1.0, 0.5))  # top at 0.5


def _box_on(gap, x0):
    """A 0.4 x 0.4 box whose bottom is ``gap`` above the table top, from x0 (the table ends at
    x = 1: x0 = 0.8 leaves half the box over it, 0.88 about 30 %)."""
    return ("box", (x0, 0.3, 0.5 + gap), (x0 + 0.4, 0.7, 0.8 + gap))


def test_resting_within_3cm_on_half_the_footprint_is_supported():
    floor = ("floor", (-1.0, -1.0, -0.1), (3.0, 3.0, 0.0))
    assert _supports([floor, TABLE, _box_on(0.0, 0.3)]) == {2: 1}
    assert _supports([floor, TABLE, _box_on(0.025, 0.3)]) == {2: 1}  # 2.5 cm: rests
    assert _supports([floor, TABLE, _box_on(0.05, 0.3)]) == {}  # 5 cm gap: floats
    assert _supports([floor, TABLE, _box_on(0.0, 0.78)]) == {2: 1}  # 55 % over the table
    assert _supports([floor, TABLE, _box_on(0.0, 0.88)]) == {}  # 30 % over the table
    # the floor (structure) and a rug support nothing; side by side on one shelf: no relation
    assert _supports([floor, ("rug", (0, 0, 0), (2, 2, 0.01)), _box_on(-0.49, 0.3)]) == {}
    assert _supports([TABLE, _box_on(0.0, 0.1), _box_on(0.0, 0.5)]) == {1: 0, 2: 0}


def test_stacked_objects_rest_on_the_one_below():
    parts = [TABLE, ("book", (0.2, 0.2, 0.5), (0.6, 0.5, 0.55)),
             ("cup", (0.3, 0.3, 0.56), (0.4, 0.4, 0.66))]  # 1 cm over the book, 6 cm over the table
    assert _supports(parts) == {1: 0, 2: 1}


def test_the_unseen_top_under_an_object_counts():
    """As a scan has it: the tv stand's top is a ring round the tv (nothing under the tv, no
    underside), the tv's own bottom is missing too."""
    from acejax.world.mesh import boxes_to_triangles

    ring = [((0.0, 0.0, 0.45), (1.2, 0.1, 0.5)), ((0.0, 0.3, 0.45), (1.2, 0.4, 0.5)),
            ((0.0, 0.1, 0.45), (0.2, 0.3, 0.5)), ((1.0, 0.1, 0.45), (1.2, 0.3, 0.5)),
            ((0.0, 0.0, 0.0), (0.05, 0.05, 0.45))]  # one leg
    tv = [((0.2, 0.1, 0.51), (1.0, 0.3, 1.0))]
    parts = ring + tv
    v, f = boxes_to_triangles(np.array([b[0] for b in parts]), np.array([b[1] for b in parts]))
    fi = np.repeat(np.array([1] * len(ring) + [2], np.int32), 12)
    keep = np.ones(len(f), bool)
    keep[-12:] &= ~np.all(v[f[-12:]][..., 2] < 0.52, axis=1)  # the tv seen from above only
    cats = {1: "tv stand", 2: "tv"}
    assert support_ids(v, f[keep], fi[keep], cats) == {2: 1}
    # lifted 5 cm off the stand it floats
    v2 = v.copy()
    v2[-8:, 2] += 0.04
    assert support_ids(v2, f[keep], fi[keep], cats) == {}


def test_procedural_supports_are_recovered(house):
    """A procedural house's mesh without its support attributes: the geometry gives every
    support the generator set, and no other."""
    m = house_mesh(house)
    bare = SceneMesh(m.vertices, m.faces, m.face_instance, m.face_rgb,
                     {k: {a: v for a, v in d.items() if a != "support_id"}
                      for k, d in m.instances.items()})
    lvl = MeshLevel(MeshSceneSource(bare, np.array([[*house.start_xy, 0.0]])), extent_m=25.6)
    want = [i.support_id for i in house.instances]
    assert sum(s >= 0 for s in want) > 20
    assert [i.support_id for i in lvl.house.instances] == want
    on = next(i for i in lvl.house.instances if i.support_id >= 0)
    sup = house.instances[on.support_id].category
    assert f" on the {sup}" in describe_instance(lvl.house, on.id)


def test_tv_on_the_tv_stand_of_a_scan(two_storeys):
    m = house_mesh(two_storeys)
    bare = dataclasses.replace(m, instances={k: {"category": d["category"]}
                                             for k, d in m.instances.items()})
    lvl = MeshLevel(MeshSceneSource(bare, np.array([[3.5, 2.0, 0.0]])), extent_m=12.8)
    cat = {i.id: i.category for i in lvl.house.instances}
    sup = {cat[i.id]: cat.get(i.support_id) for i in lvl.house.instances if i.support_id >= 0}
    assert sup == {"tv": "tv stand"}
    assert sum(i.support_id >= 0 for i in lvl.house.instances) == 2  # one tv per storey
