"""Scene meshes: GLB round trip with instance ids, PLY/OBJ labels, up-axis conversion, errors."""

import os

import numpy as np
import pytest

from acejax.world import mesh as M
from acejax.world.mesh import SceneFileError, export_glb, house_mesh, load_scene_mesh, read_semantic_txt


def test_glb_round_trip_keeps_instances_and_geometry(house, tmp_path):
    path = tmp_path / "house.glb"
    export_glb(house, path)
    ref = house_mesh(house)
    got = load_scene_mesh(path)
    assert len(got.vertices) == len(ref.vertices) == 8 * len(house.boxes)
    assert got.num_faces == ref.num_faces == 12 * len(house.boxes)
    np.testing.assert_array_equal(got.face_instance, ref.face_instance)
    np.testing.assert_allclose(got.vertices, ref.vertices, atol=1e-6)
    np.testing.assert_array_equal(got.faces, ref.faces)
    np.testing.assert_array_equal(got.face_rgb, ref.face_rgb)
    assert got.instances[5]["category"] == house.instances[5].category
    assert {k: v["category"] for k, v in got.instances.items()} == {i.id: i.category for i in house.instances}
    # the file itself is y-up (glTF): read as stored, z and y swap
    raw = load_scene_mesh(path, up="z")
    np.testing.assert_allclose(raw.vertices[:, 1], ref.vertices[:, 2], atol=1e-6)
    np.testing.assert_allclose(raw.vertices[:, 2], -ref.vertices[:, 1], atol=1e-6)
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".tmp")]


def test_house_mesh_triangles_are_outward(house):
    m = house_mesh(house)
    tri = m.vertices[m.faces[:12]].astype(np.float64)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    centre = (house.boxes.lo[0] + house.boxes.hi[0]) / 2
    assert np.all(np.sum(n * (tri.mean(1) - centre), 1) > 0)


PLY = """ply
format ascii 1.0
element vertex 4
property float x
property float y
property float z
property uchar red
property uchar green
property uchar blue
element face 2
property list uchar int vertex_indices
property int object_id
end_header
0 0 0 255 0 0
1 0 0 255 0 0
0 1 0 0 0 255
1 1 1 0 0 255
3 0 1 2 7
3 1 3 2 11
"""


def test_ply_with_face_labels_and_without(tmp_path):
    p = tmp_path / "a.ply"
    p.write_text(PLY)
    m = load_scene_mesh(p)
    np.testing.assert_array_equal(m.face_instance, [7, 11])
    np.testing.assert_array_equal(m.face_rgb, [[255, 0, 0], [255, 0, 0]])
    assert m.vertices.dtype == np.float32 and m.faces.dtype == np.int32
    q = tmp_path / "b.ply"
    q.write_text(PLY.replace("property int object_id\n", "").replace(" 7\n", "\n").replace(" 11\n", "\n"))
    np.testing.assert_array_equal(load_scene_mesh(q).face_instance, [-1, -1])
    # Habitat-style y-up conversion on request
    y = load_scene_mesh(p, up="y")
    np.testing.assert_allclose(y.vertices[3], [1, -1, 1])


def test_obj_objects_become_instances(tmp_path):
    p = tmp_path / "a.obj"
    p.write_text("o instance_4\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4 3\n"
                 "o lamp\nv 0 0 1\nv 1 0 1\nv 0 1 1\nf -3 -2 -1\n")
    m = load_scene_mesh(p)
    np.testing.assert_array_equal(m.face_instance, [4, 4, -1])
    np.testing.assert_array_equal(m.faces, [[0, 1, 3], [0, 3, 2], [4, 5, 6]])
    assert m.face_rgb is None


def test_hm3d_semantic_colours(tmp_path):
    p = tmp_path / "s.ply"
    p.write_text(PLY.replace("property int object_id\n", "").replace(" 7\n", "\n").replace(" 11\n", "\n"))
    txt = tmp_path / "s.semantic.txt"
    txt.write_text('HM3D Semantic Annotations\n3,FF0000,"chair",1\n9,0000FF,"sofa",2\n')
    m = load_scene_mesh(p, semantic_txt=txt)
    np.testing.assert_array_equal(m.face_instance, [3, 3])
    assert m.instances[9]["category"] == "sofa"
    bad = tmp_path / "bad.semantic.txt"
    bad.write_text("1,nothex,chair,1\n")
    with pytest.raises(SceneFileError, match="bad.semantic.txt:1"):
        read_semantic_txt(bad)


@pytest.mark.parametrize("name,content,match", [
    ("missing.glb", None, "no such file"),
    ("scene.stl", b"solid x\nendsolid x\n", "unsupported mesh format"),
    ("garbage.glb", b"this is not a glb file", "cannot read GLB"),
    ("trunc.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n", "trunc.ply"),
    ("bad.obj", b"v 0 0 0\nv 1 x 0\n", "bad.obj:2"),
    ("empty.obj", b"# nothing\n", "no triangles"),
    ("range.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "out of range"),
])
def test_malformed_files_name_the_file(tmp_path, name, content, match):
    p = tmp_path / name
    if content is not None:
        p.write_bytes(content)
    with pytest.raises(SceneFileError, match=match) as e:
        load_scene_mesh(p)
    assert name in str(e.value)
    assert issubclass(SceneFileError, ValueError)


def test_failed_export_leaves_nothing(house, tmp_path, monkeypatch):
    target = tmp_path / "h.glb"

    def boom(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(M.os, "replace", boom)
    with pytest.raises(OSError):
        export_glb(house, target)
    assert os.listdir(tmp_path) == []
    monkeypatch.undo()
    with pytest.raises(SceneFileError, match="does not exist"):
        export_glb(house, tmp_path / "no" / "h.glb")


def test_face_colours_look_up_their_instances_like_the_table():
    from acejax.world.mesh import _labels_of_colours
    rng = np.random.default_rng(0)
    table = {tuple(int(x) for x in rng.integers(0, 256, 3)): (i, f"c{i}") for i in range(1, 60)}
    known = np.array(list(table), np.uint8)
    rgb = np.concatenate([known[rng.integers(0, len(known), 500)],
                          rng.integers(0, 256, (50, 3)).astype(np.uint8)])
    want = [table.get(tuple(int(c) for c in col), (-1, ""))[0] for col in rgb]
    np.testing.assert_array_equal(_labels_of_colours(rgb, table), want)
    assert (_labels_of_colours(rgb, {}) == -1).all()
