"""SceneBank with mesh scenes: resolution, errors before work, Warp geometry, observe."""

import jax.numpy as jnp
import numpy as np
import pytest

from acejax.config import CameraConfig, SimConfig
from acejax.mapping.state import init_map
from acejax.render.mesh import MeshScene
from acejax.render.types import BoxScene
from acejax.run.bank import SceneBank, SceneKeyError
from acejax.run.device import observe
from acejax.world.house import generate_house
from acejax.world.mesh import SceneFileError, export_glb, house_mesh
from acejax.world.mesh_scene import MeshSceneSource
from acejax.world.scene_files import SceneFiles

SIM = SimConfig(camera=CameraConfig(width=64, height=64, views=4))


@pytest.fixture(scope="module")
def house():
    return generate_house(1)


@pytest.fixture(scope="module")
def banks(house):
    start = np.array([[*house.start_xy, 0.0]])
    mesh = SceneBank(["scan", "house-1"], SIM,
                     meshes={"scan": MeshSceneSource(house_mesh(house), start)})
    box = SceneBank(["house-1"], SIM)
    yield mesh, box
    mesh.close()


def test_a_mesh_run_packs_every_scene_for_warp(banks, house):
    mesh, box = banks
    assert mesh.renderer == "mesh" and isinstance(mesh.geometry, MeshScene)
    assert mesh.boxes is None and mesh.geometry.num_scenes == 2
    assert box.renderer == "box" and isinstance(box.geometry, BoxScene)
    scan = mesh["scan"]
    assert scan.level is not None and mesh["house-1"].level is None
    # same reachable area as the procedural house on the same grid
    from acejax.world.navgrid import navgrid
    ref = navgrid(house, spec=scan.nav.spec)
    assert (ref.reachable == scan.nav.reachable).mean() > 0.999
    cells = scan.view_point_cells([house.objects[0].id, house.objects[1].id])
    assert cells.ndim == 2 and scan.nav.reachable[cells[:, 0], cells[:, 1]].all()
    # map grids: the bank's bounds give the navigable grid's origin
    maps = init_map((mesh.bounds_lo, mesh.bounds_hi), SIM.map)
    np.testing.assert_allclose(np.asarray(maps.origin[0, :2]), scan.nav.spec.origin, atol=1e-5)


def test_observe_renders_mesh_scenes_like_boxes(banks, house):
    """Two slots at the same poses in the mesh scene (Warp) and the box scene (JAX): the
    instance buffers agree (the renderers agree to >= 99 % on a triangulated house)."""
    mesh, box = banks
    xy = mesh["scan"].snap(house.start_xy)
    pose = jnp.asarray([[xy[0], xy[1], 0.3], [xy[0], xy[1], 1.9]], jnp.float32)
    cov = jnp.full((2,), 3.5)
    m_maps = init_map((mesh.bounds_lo[[0, 0]], mesh.bounds_hi[[0, 0]]), SIM.map)
    b_maps = init_map((box.bounds_lo[[0, 0]], box.bounds_hi[[0, 0]]), SIM.map)
    om, m_maps, fm = observe(mesh.geometry, m_maps, jnp.zeros(2, jnp.int32), pose, cov, SIM.camera)
    ob, b_maps, fb = observe(box.geometry, b_maps, jnp.zeros(2, jnp.int32), pose, cov, SIM.camera)
    agree = (np.asarray(om.instance) == np.asarray(ob.instance)).mean()
    assert agree >= 0.99
    hit = np.asarray(ob.depth) > 0
    np.testing.assert_allclose(np.asarray(om.depth)[hit], np.asarray(ob.depth)[hit], atol=2e-3)
    assert np.asarray(m_maps.explored).sum() > 0 and np.asarray(fm.valid).shape == (2, 16)


def test_files_are_found_before_any_is_loaded(tmp_path, house, monkeypatch):
    export_glb(house, tmp_path / "A.basis.glb")
    loads = []
    real = SceneFiles.load
    monkeypatch.setattr(SceneFiles, "load", lambda self: loads.append(self.mesh) or real(self))
    with pytest.raises(SceneFileError, match="no mesh for scene 'B.basis.glb'"):
        SceneBank(["A.basis.glb", "B.basis.glb"], SIM, scene_dir=tmp_path)
    with pytest.raises(SceneFileError, match=r"nope\.glb: no such file"):
        SceneBank(["A.basis.glb", "x"], SIM, scene_dir=tmp_path,
                  meshes={"x": tmp_path / "nope.glb"})
    assert loads == []  # nothing was loaded before the error
    (tmp_path / "C.glb").write_bytes(b"\x00garbage")
    with pytest.raises(SceneFileError, match="C.glb"):
        SceneBank(["C"], SIM, scene_dir=tmp_path)
    with pytest.raises(SceneKeyError, match="procedural"):
        SceneBank(["00800-TEEsavR23oF"], SIM)
    # found by the scene folder, labels from the exported file, level from the largest floor
    bank = SceneBank(["A.basis.glb"], SIM, scene_dir=tmp_path)
    try:
        sc = bank["A.basis.glb"]
        assert sc.level.floor_z == pytest.approx(0.0, abs=1e-6)
        assert [i.category for i in sc.house.instances] == [i.category for i in house.instances]
        assert sc.nav.reachable.sum() > 1000
    finally:
        bank.close()
