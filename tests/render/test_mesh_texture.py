"""Textured rendering of mesh scenes and texture-encoded semantics (HM3DSem), on tiny GLBs built
here with trimesh; references are NumPy ray/plane intersections in UV space."""

import logging
import subprocess
import sys
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

from acejax.render import camera
from acejax.world.mesh import load_scene_mesh
from acejax.world.scene_files import SceneFiles, find_scene_files

from .textured_scenes import (camera_rays, checkerboard, expected_texel, hex_rgb, quad,
                              quad_fan, texel_margin, textured, vertex_coloured, write_glb)

mesh_mod = pytest.importorskip("acejax.render.mesh", reason="warp-lang is not installed")

W, H = 40, 30
K = camera.intrinsics(W, H, 90.0)


def render_one(mesh, xy, yaw, tilt_deg, height_m=1.5):
    """Render one view of ``mesh``: (obs of view 0 as numpy arrays, T [4, 4] numpy)."""
    T = camera.camera_pose(jnp.array([[xy]], jnp.float32), jnp.array([[yaw]], jnp.float32),
                           height_m, tilt_deg)
    scene = mesh_mod.pack_meshes([mesh])
    try:
        obs = mesh_mod.render_mesh(scene, jnp.zeros(1, jnp.int32), T, K, W, H)
        out = {k: np.asarray(getattr(obs, k))[0, 0] for k in ("rgb", "depth", "instance")}
    finally:
        mesh_mod.release_meshes(scene)
    return out, np.asarray(T)[0, 0]


# A wall in the plane x = 2, 3 m wide (y from 1.5 to -1.5: left to right for a camera at the
# origin facing +x) and 2 m high (z 0.5..2.5), facing the camera; its UVs run u 0 -> 2 (the
# texture repeats twice) left to right and v 0 -> 1 bottom to top.
WALL = dict(p0=(2.0, 1.5, 0.5), du=(0.0, -3.0, 0.0), dv=(0.0, 0.0, 2.0))
WALL_UV = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])


def wall_uv_at(y, z):
    """Trimesh UV of the wall's point (2, y, z): the affine map its corners define."""
    return np.stack([2.0 * (1.5 - y) / 3.0, (z - 0.5) / 2.0], -1)


def test_checkerboard_wall_renders_its_exact_texels(tmp_path):
    image = checkerboard(4, 8)
    v, f = quad(**WALL)
    write_glb(tmp_path / "wall.glb", {"wall": textured(v, f, WALL_UV, image)})
    mesh = load_scene_mesh(tmp_path / "wall.glb")
    assert mesh.texture is not None and len(mesh.texture.images) == 1
    np.testing.assert_array_equal(mesh.texture.images[0], image)
    np.testing.assert_allclose(mesh.vertices[mesh.faces[0]], v[f[0]], atol=1e-6)

    yaw, tilt = 0.2, -10.0
    obs, T = render_one(mesh, (0.0, 0.0), yaw, tilt)
    # NumPy reference: where each pixel's ray meets the wall's plane, in UV space.
    o, d = camera_rays(np.asarray(K), T, W, H)
    t = (2.0 - o[0]) / d[..., 0]
    p = o + t[..., None] * d
    y, z = p[..., 1], p[..., 2]
    inner = (t > 0) & (np.abs(y) < 1.48) & (z > 0.52) & (z < 2.48)  # clear of the wall's edges
    near = (t > 0) & (np.abs(y) < 1.52) & (z > 0.48) & (z < 2.52)
    uv = wall_uv_at(y, z)
    safe = inner & (texel_margin(image, uv) > 0.05)  # not on a texel border
    assert safe.sum() > 300 and (~near).sum() > 50
    want = expected_texel(image, uv)
    np.testing.assert_array_equal(obs["rgb"][safe], want[safe])
    # z-depth of the plane hit, and nothing where the rays miss the wall
    z_cam = (p - o) @ T[:3, 2]
    np.testing.assert_allclose(obs["depth"][inner], z_cam[inner], rtol=1e-4)
    assert np.all(obs["depth"][~near] == 0) and np.all(obs["rgb"][~near] == 0)
    # both checkerboard colours, and texels of both repeats of the texture
    assert set(np.unique(obs["rgb"][safe][:, 0])) == {40, 255}
    assert (uv[safe][:, 0] < 1).any() and (uv[safe][:, 0] > 1).any()


def test_untextured_mesh_falls_back_to_vertex_colours(tmp_path):
    floor_v, floor_f = quad((0.0, -2.0, 0.0), (4.0, 0.0, 0.0), (0.0, 4.0, 0.0))
    wall_v, wall_f = quad(**WALL)
    colour = np.array([90, 140, 200], np.uint8)
    write_glb(tmp_path / "plain.glb", {"floor": vertex_coloured(floor_v, floor_f, colour)})
    plain = load_scene_mesh(tmp_path / "plain.glb")
    assert plain.texture is None
    np.testing.assert_array_equal(plain.face_rgb, np.tile(colour, (2, 1)))
    reference = mesh_mod.TriangleMesh(plain.vertices, plain.faces, plain.face_instance,
                                      plain.face_rgb)
    a, _ = render_one(plain, (0.5, 0.0), 0.0, -40.0)
    b, _ = render_one(reference, (0.5, 0.0), 0.0, -40.0)
    assert (a["depth"] > 0).mean() > 0.5
    np.testing.assert_array_equal(a["rgb"], b["rgb"])  # shaded vertex colour

    # A scan mixing a textured part and a vertex-coloured one: each keeps its own colours.
    image = checkerboard(4, 8)
    write_glb(tmp_path / "mixed.glb", {"floor": vertex_coloured(floor_v, floor_f, colour),
                                       "wall": textured(wall_v, wall_f, WALL_UV, image)})
    mixed = load_scene_mesh(tmp_path / "mixed.glb")
    untextured = mixed.texture.face_image < 0
    assert untextured.sum() == 2
    np.testing.assert_array_equal(mixed.face_rgb[untextured], np.tile(colour, (2, 1)))
    c, _ = render_one(mixed, (0.5, 0.0), 0.0, -40.0)
    floor_px = a["depth"] > 0
    floor_px &= np.isclose(c["depth"], a["depth"], rtol=1e-5)
    assert floor_px.sum() > 100
    np.testing.assert_array_equal(c["rgb"][floor_px], a["rgb"][floor_px])
    wall_px = (c["depth"] > 0) & ~floor_px
    palette = {tuple(x) for x in image.reshape(-1, 3)}
    assert wall_px.sum() > 50
    assert all(tuple(x) in palette for x in c["rgb"][wall_px])


# HM3DSem-style semantic mesh: instance colours as texels of an atlas of 4x4-texel cells, one
# cell per face, named by a .semantic.txt.
SEM_TXT = ('HM3D Semantic Annotations\n3,A01E14,"floor",0\n7,1EA03C,"wall",0\n'
           '12,2850C8,"picture",0\n')
IDS = {"A01E14": 3, "1EA03C": 7, "2850C8": 12}


def semantic_atlas_scene():
    """(trimesh of a floor, a wall and a picture, one texture cell per face; face instance ids
    [F]; the atlas image). Face 6 (a wall face) has one corner in face 1's cell (the floor's):
    it must still be the wall's, with a warning."""
    quads = [(quad((0.0, -2.0, 0.0), (4.0, 0.0, 0.0), (0.0, 4.0, 0.0)), "A01E14"),
             (quad((4.0, 2.0, 0.0), (0.0, -4.0, 0.0), (0.0, 0.0, 2.5)), "1EA03C"),
             (quad((3.95, 0.5, 1.0), (0.0, -1.0, 0.0), (0.0, 0.0, 0.8)), "2850C8"),
             (quad((4.0, 2.0, 2.5), (0.0, -4.0, 0.0), (0.0, 0.0, 0.3)), "1EA03C")]
    cells = 4  # a 4x4 grid of 4x4-texel cells
    atlas = np.zeros((16, 16, 3), np.uint8)  # unused cells black (no instance)
    verts, faces, uv, ids = [], [], [], []
    corner = np.array([[0.5, 0.5], [3.5, 0.5], [3.5, 3.5]]) / 16.0  # texel units -> uv
    for (v, f), hexc in quads:
        for tri in f:
            k = len(ids)
            r, c = divmod(k, cells)
            atlas[4 * r:4 * r + 4, 4 * c:4 * c + 4] = hex_rgb(hexc)
            # trimesh UVs: v up, so image row 4r is v = 1 - 4r/16
            cuv = np.stack([c * 4 / 16 + corner[:, 0], 1.0 - (r * 4 / 16 + corner[:, 1])], -1)
            if k == 6:  # corner 0 from texel (8.5, 4.5) to (6, 2): in cell (0, 1), face 1's
                cuv[0] += [-2.5 / 16, 2.5 / 16]
            verts.append(v[tri])
            faces.append(np.arange(3 * k, 3 * k + 3))
            uv.append(cuv)
            ids.append(IDS[hexc])
    v = np.concatenate(verts)
    return textured(v, np.stack(faces), np.concatenate(uv), atlas), np.array(ids), atlas


def test_semantic_texture_atlas_labels_each_face(tmp_path, caplog):
    m, ids, atlas = semantic_atlas_scene()
    write_glb(tmp_path / "s.semantic.glb", {"scan": m})
    (tmp_path / "s.semantic.txt").write_text(SEM_TXT)
    assert tuple(atlas[5, 9]) == hex_rgb("1EA03C") and tuple(atlas[2, 6]) == hex_rgb("A01E14")
    with caplog.at_level(logging.WARNING, logger="acejax.world.mesh"):
        mesh = load_scene_mesh(tmp_path / "s.semantic.glb", semantic_txt=tmp_path / "s.semantic.txt")
    np.testing.assert_array_equal(mesh.face_instance, ids)
    assert {i: a["category"] for i, a in mesh.instances.items()} == {3: "floor", 7: "wall",
                                                                     12: "picture"}
    assert mesh.texture is None  # instance colours are not what a person sees
    assert "1 of 8 textured faces" in caplog.text

    # rendered instance ids: those of the faces the rays hit (a reference with the same
    # geometry and the expected labels given directly)
    ref = mesh_mod.TriangleMesh(mesh.vertices, mesh.faces, ids.astype(np.int32), mesh.face_rgb)
    a, _ = render_one(mesh, (1.0, 0.3), 0.0, -15.0)
    b, _ = render_one(ref, (1.0, 0.3), 0.0, -15.0)
    np.testing.assert_array_equal(a["instance"], b["instance"])
    assert set(np.unique(a["instance"])) - {-1} == {3, 7, 12}


def test_undecodable_texture_renders_untextured_with_a_warning(tmp_path, caplog):
    v, f = quad(**WALL)
    write_glb(tmp_path / "w.glb", {"wall": textured(v, f, WALL_UV, checkerboard(4, 8))})
    data = bytearray((tmp_path / "w.glb").read_bytes())
    png = data.find(b"\x89PNG")
    data[png:png + 8] = b"\xabKTX 20\xbb"  # what a KTX2 (Basis Universal) image starts with
    (tmp_path / "w.glb").write_bytes(bytes(data))
    with caplog.at_level(logging.WARNING, logger="acejax.world.mesh"):
        mesh = load_scene_mesh(tmp_path / "w.glb")
    assert mesh.texture is None
    assert "w.glb: 2 faces have UVs but no base-colour image" in caplog.text


def basis_semantic_pair(folder: Path):
    """A scan in HM3D's layout: scan.basis.glb (floor, wall, picture, each its own checkerboard
    texture, two triangles per quad), scan.semantic.glb (the same quads as 4-triangle fans,
    vertex-coloured by instance, in another order) and scan.semantic.txt. Returns the three
    images by instance id."""
    floor = ((0.0, -2.0, 0.0), (4.0, 0.0, 0.0), (0.0, 4.0, 0.0))
    wall = ((4.0, 2.0, 0.0), (0.0, -4.0, 0.0), (0.0, 0.0, 2.5))
    picture = ((3.95, 0.5, 1.0), (0.0, -1.0, 0.0), (0.0, 0.0, 0.8))
    uv = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    images = {}
    basis = {}
    for k, (iid, q) in enumerate([(3, floor), (7, wall), (12, picture)]):
        img = checkerboard(4, 4)
        img[..., 2] += np.uint8(80 * k)  # each object's texels are its own colours
        images[iid] = img
        basis[f"part{k}"] = textured(*quad(*q), uv, img)
    write_glb(folder / "scan.basis.glb", basis)
    hexes = {3: "A01E14", 7: "1EA03C", 12: "2850C8"}
    semantic = {f"s{iid}": vertex_coloured(*quad_fan(*q), hex_rgb(hexes[iid]))
                for iid, q in [(12, picture), (3, floor), (7, wall)]}
    write_glb(folder / "scan.semantic.glb", semantic)
    (folder / "scan.semantic.txt").write_text(SEM_TXT)
    return images


def test_basis_and_semantic_meshes_render_aligned(tmp_path):
    folder = tmp_path / "val" / "00001-scan"
    folder.mkdir(parents=True)
    images = basis_semantic_pair(folder)
    files = find_scene_files("00001-scan", tmp_path)
    assert files == SceneFiles(folder / "scan.semantic.glb", folder / "scan.semantic.txt",
                               folder / "scan.basis.glb")
    mesh = files.load()
    assert mesh.source.endswith("scan.basis.glb") and len(mesh.texture.images) == 3
    np.testing.assert_array_equal(mesh.face_instance, [3, 3, 7, 7, 12, 12])
    assert mesh.instances[12]["category"] == "picture"

    obs, _ = render_one(mesh, (1.0, 0.4), -0.1, -15.0)
    hit = obs["depth"] > 0
    assert hit.mean() > 0.6
    # pixel for pixel: every pixel shows a texel of the object its instance id names
    owner = {tuple(c): iid for iid, img in images.items() for c in img.reshape(-1, 3)}
    shown = np.array([owner.get(tuple(c), -2) for c in obs["rgb"][hit]])
    np.testing.assert_array_equal(shown, obs["instance"][hit])
    assert set(np.unique(shown)) == {3, 7, 12}
    # and the ids and depth are the semantic mesh's own, where it is cast on its own
    sem = load_scene_mesh(files.mesh, semantic_txt=files.semantic_txt)
    ref, _ = render_one(sem, (1.0, 0.4), -0.1, -15.0)
    assert np.mean(ref["instance"] == obs["instance"]) >= 0.99
    assert np.mean(np.abs(ref["depth"] - obs["depth"]) < 1e-4) >= 0.99


def test_textured_scenes_share_one_atlas_per_bank(tmp_path):
    # Two textured scans (and an untextured one) in one bank: each renders its own texels,
    # as it does packed alone, whatever precedes it in the atlas.
    v, f = quad(**WALL)
    write_glb(tmp_path / "a.glb", {"wall": textured(v, f, WALL_UV, checkerboard(4, 8))})
    other = checkerboard(6, 3)[::-1].copy()
    write_glb(tmp_path / "b.glb", {"wall": textured(v, f, WALL_UV[:, ::-1], other)})
    a, b = load_scene_mesh(tmp_path / "a.glb"), load_scene_mesh(tmp_path / "b.glb")
    plain = mesh_mod.TriangleMesh(a.vertices, a.faces, a.face_instance, a.face_rgb)
    bank = mesh_mod.pack_meshes([plain, a, b])
    assert bank.texels.shape == (4 * 8 + 6 * 3, 3)
    np.testing.assert_array_equal(bank.image_info, [[0, 8, 4], [32, 3, 6]])
    T = camera.camera_pose(jnp.zeros((3, 1, 2)), jnp.full((3, 1), 0.2), 1.5, -10.0)
    try:
        obs = mesh_mod.render_mesh(bank, jnp.arange(3, dtype=jnp.int32), T, K, W, H)
    finally:
        mesh_mod.release_meshes(bank)
    for s, m in enumerate([plain, a, b]):
        alone, _ = render_one(m, (0.0, 0.0), 0.2, -10.0)
        np.testing.assert_array_equal(np.asarray(obs.rgb)[s, 0], alone["rgb"])
    assert not np.array_equal(np.asarray(obs.rgb)[1, 0], np.asarray(obs.rgb)[2, 0])
    # the levels of one scan hold the same images: packed once, both levels index them
    shared = mesh_mod.pack_meshes([a, b, a])
    try:
        assert shared.texels.shape == (4 * 8 + 6 * 3, 3) and len(shared.image_info) == 2
        fi = np.asarray(shared.face_image).reshape(3, -1)
        np.testing.assert_array_equal(fi[2], fi[0])
    finally:
        mesh_mod.release_meshes(shared)


def test_pack_meshes_rejects_malformed_textures():
    from acejax.render.types import SceneError
    from acejax.world.texture import MeshTexture

    v, f = quad(**WALL)
    good = MeshTexture((checkerboard(2, 2),), np.zeros(2, np.int32), np.zeros((2, 3, 2), np.float32))
    m = lambda t: mesh_mod.TriangleMesh(v.astype(np.float32), f.astype(np.int32),
                                        np.zeros(2, np.int32), np.zeros((2, 3), np.uint8), t)
    mesh_mod.release_meshes(mesh_mod.pack_meshes([m(good)]))
    with pytest.raises(SceneError, match=r"meshes\[0\]\.texture\.face_image: image index"):
        mesh_mod.pack_meshes([m(MeshTexture(good.images, np.array([0, 1], np.int32), good.face_uv))])
    with pytest.raises(SceneError, match=r"meshes\[0\]\.texture\.face_uv: expected shape"):
        mesh_mod.pack_meshes([m(MeshTexture(good.images, good.face_image, good.face_uv[:1]))])
    with pytest.raises(SceneError, match=r"meshes\[0\]\.texture\.images\[0\]"):
        mesh_mod.pack_meshes([m(MeshTexture((np.zeros((2, 2, 4), np.uint8),), good.face_image,
                                            good.face_uv))])


def test_warp_starts_silently_on_a_cpu_machine():
    # A fresh interpreter that imports the render kernels (as acejax.render.mesh does) and
    # launches a Warp kernel on the CPU: no greeting, no module-load line, no native "no CUDA
    # driver" warning. (JAX is left out: its import alone takes seconds here.)
    code = ("import numpy as np, kernels.mesh_raycast\n"
            "from kernels.mesh_closest import closest_faces\n"
            "v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)\n"
            "print(closest_faces(v, np.array([[0, 1, 2]]), [[0.2, 0.2, 0.1]], 1.0)[0])\n")
    root = Path(__file__).resolve().parents[2]
    done = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split()[-1] == "0"
    assert "CUDA driver" not in done.stderr and "Warp" not in done.stderr, done.stderr
    assert "Warp" not in done.stdout, done.stdout
