"""`acejax world describe / render` and the top-down map."""

import argparse
import json

import cv2
import numpy as np
import pytest

from acejax.world import commands
from acejax.world.mesh import SceneFileError
from acejax.world.topdown import ROOM_COLORS, render_topdown


def run(argv, capsys):
    parser = argparse.ArgumentParser()
    commands.add_arguments(parser)
    rc = commands.main(parser.parse_args(argv))
    return rc, capsys.readouterr().out


def test_describe_prints_one_json_object(capsys, houses):
    rc, out = run(["describe", "--seed", "3"], capsys)
    assert rc == 0 and out.count("\n") == 1
    d = json.loads(out)
    h = houses[3]
    assert [r["type"] for r in d["rooms"]] == [r.type for r in h.rooms]
    assert d["rooms"][0]["area_m2"] == pytest.approx(h.rooms[0].area_m2, abs=1e-3)
    assert sum(d["objects"].values()) == d["num_objects"] == len(h.objects)
    assert 10.0 < d["navigable_area_m2"] < d["floor_area_m2"]
    assert len(d["bounds"]["lo"]) == 3 and d["bounds"]["hi"][2] > 2.5


def test_bad_seed_is_refused(capsys):
    with pytest.raises(SystemExit, match="--seed"):
        run(["describe", "--seed", "-4"], capsys)


def test_topdown_shows_rooms_and_start(house):
    img = render_topdown(house, px_per_m=20)
    assert img.dtype == np.uint8 and img.ndim == 3
    colours = {tuple(c) for c in img.reshape(-1, 3)[::7]}
    # every room type present has its (tinted or plain) colour somewhere on the map
    for r in house.rooms:
        base = np.array(ROOM_COLORS[r.type], float)
        near = [c for c in colours if np.abs(np.array(c, float) - base).max() < 40]
        assert near, r.type
    assert (np.all(img == (220, 30, 30), -1)).sum() > 10  # the start marker


def test_render_writes_map_and_view_strip(tmp_path, capsys):
    rc, out = run(["render", "--seed", "2", "--out", str(tmp_path), "--resolution", "32", "--views", "2"], capsys)
    assert rc == 0
    paths = json.loads(out)
    top = cv2.imread(paths["topdown"])
    strip = cv2.imread(paths["views"])
    assert top is not None and top.shape[0] > 200
    assert strip.shape[:2] == (3 * 32 + 2 * 4, 2 * 32 + 4)
    assert strip[:32, :32].std() > 0  # the RGB view is not blank


def test_view_strip_codes():
    rgb = np.zeros((1, 4, 4, 3), np.uint8)
    depth = np.array([[[0, 1, 2, 3]] * 4], np.float32)
    inst = np.array([[[-1, 3, 3, 7]] * 4], np.int32)
    s = commands.view_strip(rgb, depth, inst, gap=0)
    assert np.all(s[4:8, 0] == 0)  # no hit: black depth
    assert np.all(s[8:12, 0] == 0)  # no instance: black
    assert np.array_equal(s[8, 1], s[8, 2]) and not np.array_equal(s[8, 1], s[8, 3])


def test_stats_prints_the_table_and_writes_json(tmp_path, capsys):
    out = tmp_path / "s" / "stats.json"
    rc, text = run(["stats", "--suite", "procedural:ovon=2,houses=1,seed=5", "--out", str(out)],
                   capsys)
    d = json.loads(out.read_text())
    assert rc == 0 and d["houses"] == 1 and d["episodes"]["ovon"] == 2
    ovon = d["distributions"]["OVON start-to-goal geodesic (m)"]
    assert ovon["n"] == 2 and 1.0 <= ovon["p10"] <= ovon["median"] <= ovon["p90"] <= 30.0
    assert d["distributions"]["rooms per scene"]["n"] == 1
    assert "| rooms per scene | 1 |" in text and "HM3DSem: 14.4" in text and "arXiv:2210.05633" in text
    with pytest.raises(SystemExit, match="procedural"):
        run(["stats", "--suite", "procedural:bogus=1"], capsys)


def _hm3d_pair(folder, parts, raw_names):
    """An HM3D-style scan of boxes: <stem>.semantic.glb (y-up, instance colours per vertex)
    and <stem>.semantic.txt (colour -> id and raw category name), ids from 1."""
    import trimesh

    from acejax.world.mesh import Z_TO_Y, boxes_to_triangles

    folder.mkdir(parents=True)
    lo = np.array([p[1] for p in parts], np.float32)
    hi = np.array([p[2] for p in parts], np.float32)
    v, f = boxes_to_triangles(lo, hi)
    colours = np.array([[(7 * k) % 256, (53 * k) % 256, 10 + k] for k in range(1, len(parts) + 1)],
                       np.uint8)
    alpha = np.full((8 * len(parts), 1), 255, np.uint8)
    rgba = np.concatenate([np.repeat(colours, 8, 0), alpha], 1)
    m = trimesh.Trimesh((v.astype(np.float64) @ Z_TO_Y.T), f, vertex_colors=rgba, process=False)
    (folder / "S2ab.semantic.glb").write_bytes(m.export(file_type="glb"))
    lines = ["HM3D Semantic Annotations"] + [
        f'{k},{"".join(f"{c:02X}" for c in colours[k - 1])},"{raw_names[k - 1]}",0'
        for k in range(1, len(parts) + 1)]
    (folder / "S2ab.semantic.txt").write_text("\n".join(lines) + "\n")


@pytest.fixture(scope="module")
def hm3d_scan(tmp_path_factory):
    from .conftest import storey
    parts = (storey(0.0, 2.9) + storey(3.0, 5.6)
             + [("ceiling", (0, 0, 5.6), (8, 6, 5.7)), ("clock", (7.0, 0.2, 0.0), (7.5, 0.6, 1.8))])
    raw = ["flooring" if c == "floor" else "kitchen table" if c == "table" else
           "longcase clock" if c == "clock" else "television" if c == "tv" else c
           for c, _, _ in parts]
    folder = tmp_path_factory.mktemp("scans") / "00002-S2ab"
    _hm3d_pair(folder, parts, raw)
    return folder


def test_describe_a_scan(hm3d_scan, capsys):
    rc, out = run(["describe", "--scene", str(hm3d_scan)], capsys)
    d = json.loads(out)
    assert rc == 0 and d["scene"].endswith("S2ab.semantic.glb") and d["unlabelled_faces"] == 0
    assert [lv["floor_z"] for lv in d["levels"]] == [0.0, 3.0]
    for lv in d["levels"]:  # inside the walls less bed, table, chair, tv stand and clock;
        assert 20.0 < lv["navigable_area_m2"] < lv["slab_area_m2"] < 7.8 * 5.8 - 9.8
    assert d["num_instances"] == 22 and d["instances_without_category"] == 0
    assert d["categories"] == {"bed": 2, "ceiling": 1, "chair": 2, "dining table": 2, "floor": 2,
                               "longcase clock": 1, "tv": 2, "tv stand": 2, "wall": 8}
    assert d["unknown_categories"] == {"longcase clock": 1}  # no vocabulary name: kept
    assert d["supports"] == {"tv on tv stand": 2}
    # the stem in a folder, and the mesh file, describe the same scan
    rc, out2 = run(["describe", "--scene", str(hm3d_scan / "S2ab")], capsys)
    assert json.loads(out2)["levels"] == d["levels"]
    with pytest.raises(SceneFileError, match="nowhere/S2ab: no such mesh file or scene folder"):
        run(["describe", "--scene", "nowhere/S2ab"], capsys)


def test_describe_a_scan_without_a_floor(tmp_path, capsys):
    import trimesh
    trimesh.creation.box((1.0, 1.0, 1.0)).export(tmp_path / "crate.obj")
    rc, out = run(["describe", "--scene", str(tmp_path / "crate.obj")], capsys)
    d = json.loads(out)
    assert rc == 0 and d["levels"] == [] and d["num_instances"] == 0 and d["faces"] == 12
    assert d["bounds"] == {"lo": [-0.5, -0.5, -0.5], "hi": [0.5, 0.5, 0.5]}


def test_render_a_scan_level(hm3d_scan, tmp_path, capsys):
    rc, out = run(["render", "--scene", str(hm3d_scan / "S2ab.semantic.glb"), "--level", "1",
                   "--out", str(tmp_path), "--resolution", "24", "--views", "2",
                   "--px-per-m", "20"], capsys)
    paths = json.loads(out.splitlines()[-1])
    assert rc == 0 and paths["level"] == 1 and paths["floor_z"] == 3.0
    assert paths["topdown"].endswith("S2ab_L1_topdown.png") and paths["view_points"] > 100
    top = cv2.imread(paths["topdown"])[..., ::-1]
    # the level's bounds: its reachable area (inside the 8 x 6 m walls) and 1 m round it
    assert 6 * 20 + 40 < top.shape[0] <= 8 * 20 + 41 and 8 * 20 + 40 < top.shape[1] <= 10 * 20 + 41
    assert np.all(top == (220, 30, 30), -1).sum() > 10  # the viewing point
    assert np.all(top == (40, 90, 220), -1).sum() > 100  # view points
    strip = cv2.imread(paths["views"])
    assert strip.shape[:2] == (3 * 24 + 2 * 4, 2 * 24 + 4)
    assert strip[:24, :24].std() > 0
    x, y = paths["at"]
    assert 0.1 < x < 7.9 and 0.1 < y < 5.9
    with pytest.raises(SystemExit, match="--level=2: .* has 2 floor level"):
        run(["render", "--scene", str(hm3d_scan), "--level", "2", "--out", str(tmp_path)], capsys)
    with pytest.raises(SceneFileError, match=r"L0: no navigable cell within 0.5 m of any start "
                       r"\(first start \[1.3, 1.2\], level frame\)"):  # on the bed
        run(["render", "--scene", str(hm3d_scan), "--at", "1.3", "1.2", "--out", str(tmp_path)],
            capsys)
