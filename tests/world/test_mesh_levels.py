"""Floor levels from a scan's geometry, and the level each start is on."""

import numpy as np
import pytest

from acejax.world.mesh import house_mesh
from acejax.world.mesh_levels import floor_levels, start_levels
from acejax.world.mesh_scene import MeshLevel, MeshSceneSource


def test_two_storeys_give_two_levels_and_no_furniture_level(two_storeys):
    m = house_mesh(two_storeys)
    levels = floor_levels(m.vertices, m.faces)
    # the bed (5.3 m², walls on two sides: half enclosed, 0.5 m over a larger floor), the table
    # (4.5 m², open all round) and the roof's top (nothing rises from it) are no level
    np.testing.assert_allclose([lv.z for lv in levels], [0.0, 3.0], atol=1e-6)
    for lv in levels:
        # 7.8 x 5.8 m inside the walls, less bed, table, chair and tv stand (cells of 0.1 m)
        assert 30.0 < lv.area_m2 < 7.8 * 5.8 - 5.28 - 4.5 and lv.enclosed > 0.9


def test_start_on_a_bed_is_on_no_level(two_storeys):
    m = house_mesh(two_storeys)
    levels = floor_levels(m.vertices, m.faces)
    starts = np.array([[3.5, 2.0, 0.0], [1.3, 1.2, 0.5], [3.5, 2.0, 3.02], [20.0, 20.0, 0.0],
                       [1.3, 1.2, 3.5]])
    on, why = start_levels(m.vertices, m.faces, levels, starts)
    assert on.tolist() == [0, -1, 1, -1, -1]
    assert why[0] == why[2] == ""
    assert why[1] == ("stands on a surface at z=0.50 m, 0.50 m above floor level L0 "
                      "(z=0.00 m): furniture, not a floor")
    assert why[3] == "no floor under the start"
    assert "0.50 m above floor level L1" in why[4]
    # the level of a scan is the one its starts are on, whatever a bed start says
    lvl = MeshLevel(MeshSceneSource(m, starts[:2]), extent_m=12.8)
    assert lvl.floor_z == 0.0 and lvl.start_cells[0] is not None


def test_each_storey_gets_its_grid(two_storeys):
    m = house_mesh(two_storeys)
    lo, up = (MeshLevel(MeshSceneSource(m, np.array([[3.5, 2.0, z]])), extent_m=12.8)
              for z in (0.0, 3.0))
    assert (lo.floor_z, up.floor_z) == (0.0, 3.0)
    # without starts, a scan's level is its lowest floor
    assert MeshLevel(MeshSceneSource(m), extent_m=12.8).floor_z == 0.0
    assert up.mesh.vertices[:, 2].min() == pytest.approx(-3.1, abs=1e-5)
    # the same plan on both storeys: the same navigable cells
    assert np.array_equal(lo.nav.reachable, up.nav.reachable)
    area = lo.nav.reachable.sum() * 0.01
    assert 20.0 < area < 7.8 * 5.8 - 5.28 - 4.5
    # the upper tv is seen from the upper storey only
    tv_up = next(o.id for o in two_storeys.instances if o.category == "tv" and o.box_ids[0] > 10)
    assert len(up.view_point_cells(tv_up)) > 0 and len(lo.view_point_cells(tv_up)) == 0


def test_file_suite_levels_and_left_out_starts(two_storeys, tmp_path):
    """Episode files over a two-storey scan: each storey is a scene with its own grid and its
    episodes; a start on a bed and one off the scan are left out, each with its reason, and do
    not move the floor of the others."""
    import json

    from acejax.config import CameraConfig, SimConfig
    from acejax.tasks.habitat import position_to_habitat
    from acejax.tasks.suites import suite_from_files
    from acejax.world.mesh import export_glb

    export_glb(two_storeys, tmp_path / "S2ab.glb")
    starts = {"down": (3.5, 2.0, 0.0), "bed": (1.3, 1.2, 0.5), "up": (6.5, 2.0, 3.0),
              "up2": (3.0, 3.0, 3.0), "off": (30.0, 30.0, 0.0)}
    qs = [{"question_id": k, "episode_history": "S2ab", "question": "What is on the tv stand?",
           "answer": "a tv", "category": "object recognition",
           "position": position_to_habitat(np.array(p, np.float32)).tolist(),
           "rotation": [1.0, 0.0, 0.0, 0.0]} for k, p in starts.items()]
    (tmp_path / "questions.json").write_text(json.dumps(qs))
    sim = SimConfig(camera=CameraConfig(width=16, height=16))
    suite = suite_from_files([tmp_path / "questions.json"], scenes={"S2ab": tmp_path / "S2ab.glb"},
                             sim=sim)
    try:
        assert suite.bank.keys == ["S2ab:L0", "S2ab:L1"]
        by = {q.question_id: q for q in suite.questions}
        assert sorted(by) == ["down", "up", "up2"]
        assert by["down"].scene_id == "S2ab:L0" and by["up"].scene_id == "S2ab:L1"
        np.testing.assert_allclose(by["up"].start_position, [6.5, 2.0, 0.0], atol=1e-5)
        lo, up = suite.bank["S2ab:L0"], suite.bank["S2ab:L1"]
        assert lo.level.floor_z == 0.0 and up.level.floor_z == 3.0
        assert lo.nav.reachable.sum() > 2000 and up.nav.reachable.sum() > 2000
        for q in suite.questions:
            sc = suite.bank[q.scene_id]
            assert np.linalg.norm(sc.snap(q.start_position[:2]) - q.start_position[:2]) < 0.1
        q = tmp_path / "questions.json"  # positions in the file's y-up frame: (x, z, -y)
        assert sorted(suite.dropped) == [
            f"{q}: eqa bed: stands on a surface at z=0.50 m, 0.50 m above floor level L0 "
            "(z=0.00 m): furniture, not a floor (start at [1.3, 0.5, -1.2] in the file's frame)",
            f"{q}: eqa off: no floor under the start (start at [30.0, 0.0, -30.0] in the file's "
            "frame)"]
    finally:
        suite.bank.close()


def test_holes_in_a_floor_do_not_open_it():
    """A walled floor with unscanned patches (holes through the slab) is still a level, as
    enclosed as the whole floor: only the region's outer border decides."""
    from acejax.world.mesh import boxes_to_triangles

    from .conftest import storey

    def level(holes):
        parts = [p for p in storey(0.0, 2.9) if p[0] != "floor"]
        for x in np.arange(0.0, 8.0, 0.5):  # the floor slab as 0.5 m tiles, some missing
            for y in np.arange(0.0, 6.0, 0.5):
                if not any(abs(x + 0.25 - hx) < 0.75 and abs(y + 0.25 - hy) < 0.75
                           for hx, hy in holes):
                    parts.append(("floor", (x, y, -0.1), (x + 0.5, y + 0.5, 0.0)))
        v, f = boxes_to_triangles(np.array([p[1] for p in parts], np.float32),
                                  np.array([p[2] for p in parts], np.float32))
        return floor_levels(v, f)

    (whole,) = level([])
    (holed,) = level([(4.0, 2.0), (6.5, 2.0)])  # two 1 m x 1 m holes in the open floor
    assert holed.z == pytest.approx(0.0, abs=0.02) and holed.area_m2 < whole.area_m2 - 1.5
    assert holed.enclosed == pytest.approx(whole.enclosed, abs=1e-6)
