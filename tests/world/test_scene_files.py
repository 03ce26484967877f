import pytest

from acejax.world.category_names import canonical_category, is_walkable
from acejax.world.mesh import SceneFileError
from acejax.world.scene_files import SceneFiles, find_scene_files, scene_files, scene_stems


def test_stems_of_benchmark_scene_names():
    assert scene_stems("hm3d/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb") == ["TEEsavR23oF"]
    assert scene_stems("TEEsavR23oF.basis.glb") == ["TEEsavR23oF"]
    assert scene_stems("00824-Dd4bFSTQ8gi") == ["00824-Dd4bFSTQ8gi", "Dd4bFSTQ8gi"]
    assert scene_stems("house-3") == ["house-3"]


def test_an_unlabelled_scan_prefers_the_plain_glb(tmp_path):
    """Both HM3D meshes and no semantics: the plain .glb, whose JPEG textures decode."""
    d = tmp_path / "00800-TEEsavR23oF"
    d.mkdir()
    for name in ("TEEsavR23oF.basis.glb", "TEEsavR23oF.glb"):
        (d / name).write_bytes(b"x")
    f = find_scene_files("hm3d/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb", tmp_path)
    assert f.mesh == d / "TEEsavR23oF.glb" and f.semantic_txt is None


def test_hm3d_layout_is_found(tmp_path):
    d = tmp_path / "val" / "00824-Dd4bFSTQ8gi"
    d.mkdir(parents=True)
    for name in ("Dd4bFSTQ8gi.basis.glb", "Dd4bFSTQ8gi.semantic.glb", "Dd4bFSTQ8gi.semantic.txt"):
        (d / name).write_bytes(b"x")
    f = find_scene_files("00824-Dd4bFSTQ8gi", tmp_path)  # two levels below
    # labels from the semantic mesh, colour from the textured one beside it
    assert f == SceneFiles(d / "Dd4bFSTQ8gi.semantic.glb", d / "Dd4bFSTQ8gi.semantic.txt",
                           d / "Dd4bFSTQ8gi.basis.glb")
    assert scene_files(d / "Dd4bFSTQ8gi.semantic.glb") == f
    (d / "Dd4bFSTQ8gi.glb").write_bytes(b"x")  # HM3D's plain-texture GLB is preferred
    assert find_scene_files("00824-Dd4bFSTQ8gi", tmp_path).render == d / "Dd4bFSTQ8gi.glb"
    (d / "Dd4bFSTQ8gi.glb").unlink()
    (d / "Dd4bFSTQ8gi.semantic.txt").unlink()  # no annotations: the textured mesh
    basis = SceneFiles(d / "Dd4bFSTQ8gi.basis.glb")
    assert find_scene_files("Dd4bFSTQ8gi.basis.glb", tmp_path) == basis
    (tmp_path / "plain.ply").write_bytes(b"x")
    assert find_scene_files("plain", tmp_path).mesh == tmp_path / "plain.ply"


def test_missing_files_are_named(tmp_path):
    with pytest.raises(SceneFileError, match="no mesh for scene 'XYZ.basis.glb'.*XYZ.basis.glb"):
        find_scene_files("XYZ.basis.glb", tmp_path)
    with pytest.raises(SceneFileError, match="does not exist"):
        find_scene_files("XYZ", tmp_path / "nope")
    with pytest.raises(SceneFileError, match=r"missing\.glb: no such file"):
        scene_files(tmp_path / "missing.glb").check()
    (tmp_path / "a.semantic.glb").write_bytes(b"x")
    (tmp_path / "a.semantic.txt").write_text("1,FFFFFF,\"chair\",0\n")
    assert scene_files(tmp_path / "a.semantic.glb").semantic_txt == tmp_path / "a.semantic.txt"
    assert scene_files(tmp_path / "a.semantic.glb").render is None  # no textured partner
    with pytest.raises(SceneFileError, match=r"gone\.basis\.glb: no such file"):
        SceneFiles(tmp_path / "a.semantic.glb", None, tmp_path / "gone.basis.glb").check()


def test_corrupt_mesh_file_is_named(tmp_path):
    bad = tmp_path / "broken.glb"
    bad.write_bytes(b"not a glb at all")
    with pytest.raises(SceneFileError, match="broken.glb"):
        scene_files(bad).check().load()


def test_category_names():
    assert canonical_category("Couch") == "sofa"
    assert canonical_category("kitchen_cabinet") == "cabinet"
    assert canonical_category("  Picture ") == "picture"
    assert canonical_category("shower dial") == "shower dial"  # unknown names are kept
    assert canonical_category("door frame") == "door"
    assert is_walkable("Carpet") and is_walkable("floor") and not is_walkable("table")
